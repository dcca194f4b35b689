"""Response models of stored settings, derived from their dataclasses (one declaration per
setting, :mod:`sim.settings`): ``EvolutionSettingsPublic`` (a job's ``settings``, a best rule
set's ``settings``) and ``AnalysisSpecPublic`` (an analysis's ``spec``), with nested
``GridPublic``, ``AxisPublic``, ``ScenarioPublic``, ``BodyPublic`` and ``RulesPublic``.

Each field has its dataclass field's type, bounds, default and description, so the OpenAPI
schema documents the settings a job ran with. A stored record is served as it was stored: a
field the record leaves out (a setting added after it was written, or one left out at its
default, ``omit_default``) is left out of the answer too (:meth:`StoredModel.as_stored`), so
that an old record's JSON stays byte for byte what it was.
"""

from __future__ import annotations

import dataclasses
import typing
from typing import Any

from pydantic import (
    BaseModel,
    ConfigDict,
    Field,
    SerializerFunctionWrapHandler,
    create_model,
    model_serializer,
)

from sim.settings import describe, settings_of
from worker.analyses import AnalysisSpec
from worker.settings import EvolutionSettings, to_json_dict


class StoredModel(BaseModel):
    """The JSON form of a settings dataclass as stored: typed fields, only those given."""

    model_config = ConfigDict(extra="forbid", frozen=True, defer_build=True)

    # No return annotation: pydantic then documents the model's own fields (not "any").
    @model_serializer(mode="wrap")
    def as_stored(self, handler: SerializerFunctionWrapHandler):  # type: ignore[no-untyped-def]
        """The fields given (a stored record's keys), in their declared order."""
        data = handler(self)
        return {name: value for name, value in data.items() if name in self.model_fields_set}


_MODELS: dict[type, type[StoredModel]] = {}


def stored_model(cls: type) -> type[StoredModel]:
    """The response model ``<cls>Public`` of the settings dataclass ``cls`` (built once): one
    field per dataclass field, nested dataclasses as their own response models."""
    if cls not in _MODELS:
        _MODELS[cls] = _build(cls)
    return _MODELS[cls]


def _build(cls: type) -> type[StoredModel]:
    hints = typing.get_type_hints(cls, include_extras=True)
    declared = settings_of(cls)
    fields: dict[str, Any] = {}
    for f in dataclasses.fields(cls):
        hint = hints[f.name]
        setting = declared.get(f.name, (None, None))[1]
        kind = typing.get_args(hint)[0] if typing.get_origin(hint) is typing.Annotated else hint
        default = _default(f)
        if dataclasses.is_dataclass(kind) and isinstance(kind, type):
            hint = stored_model(kind)
            if default is not ...:
                default = hint.model_validate(to_json_dict(default))
        description = None if setting is None else describe(setting)
        fields[f.name] = (hint, Field(default, description=description))
    model: type[StoredModel] = create_model(
        f"{cls.__name__}Public", __base__=StoredModel, __doc__=cls.__doc__, **fields
    )
    return model


def _default(f: dataclasses.Field[Any]) -> Any:
    if f.default_factory is not dataclasses.MISSING:
        return f.default_factory()
    return ... if f.default is dataclasses.MISSING else f.default


if typing.TYPE_CHECKING:

    class EvolutionSettingsPublic(StoredModel): ...

    class AnalysisSpecPublic(StoredModel): ...

else:
    EvolutionSettingsPublic = stored_model(EvolutionSettings)
    AnalysisSpecPublic = stored_model(AnalysisSpec)
