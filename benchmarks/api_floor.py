"""The API app's floor: FastAPI, SQLAlchemy's ORM and pydantic alone, with as much as the app
builds at start-up, none of it slipevo's (BENCHMARKS.md, "Light processes").

    /usr/bin/time -v python benchmarks/api_floor.py
    python -c "from service.app import create_app; create_app()"   # against this

The same shape as ``create_app()`` (counted on the app at 1ee3ba8): 21 routes behind a
bearer-token dependency, 12 distinct response models with a nested model and a list of it, 3
request bodies, path, query and header parameters; a declarative ORM of 11 tables; the
PostgreSQL dialect's module imported as the store's upsert needs it. It imports nothing of
slipevo, so whatever the app takes over this is slipevo's own (its schemas, ORM models,
store and routes).
"""

from __future__ import annotations

from typing import Annotated, Any

from fastapi import APIRouter, Depends, FastAPI, Header, Query
from pydantic import BaseModel, Field
from sqlalchemy import JSON, Float, ForeignKey, Integer, String
from sqlalchemy.dialects.postgresql import insert  # noqa: F401  (a PostgreSQL store's upsert)
from sqlalchemy.orm import DeclarativeBase, Mapped, mapped_column

ROUTES, RESPONSES, BODIES, TABLES = 21, 12, 3, 11


class Base(DeclarativeBase):
    pass


def table(i: int) -> type[Base]:
    columns: dict[str, Any] = {
        "__tablename__": f"t{i}",
        "__annotations__": {"id": Mapped[int], "name": Mapped[str], "value": Mapped[float],
                            "data": Mapped[dict[str, Any]], "parent": Mapped[int]},
        "id": mapped_column(Integer, primary_key=True),
        "name": mapped_column(String(64)),
        "value": mapped_column(Float),
        "data": mapped_column(JSON),
        "parent": mapped_column(ForeignKey("t0.id")),
    }  # fmt: skip
    return type(f"T{i}", (Base,), columns)


def response(i: int) -> type[BaseModel]:
    inner = type(f"Inner{i}", (BaseModel,), {"__annotations__": {"a": int, "b": float, "c": str}})
    fields = {"id": str, "n": int, "x": float, "inner": inner, "items": list[inner],  # type: ignore[valid-type]
              "note": str | None}  # fmt: skip
    return type(f"Out{i}", (BaseModel,), {"__annotations__": fields, "note": None,
                                          "n": Field(0, ge=0)})  # fmt: skip


def body(i: int) -> type[BaseModel]:
    return type(f"In{i}", (BaseModel,), {"__annotations__": {"a": int, "b": str | None}, "b": None})


def token(authorization: Annotated[str | None, Header()] = None) -> None:
    """A bearer-token dependency (checks nothing: only its registration counts here)."""


def route(router: APIRouter, i: int, out: type[BaseModel], inp: type[BaseModel] | None) -> None:
    if inp is not None:

        def create(item: inp, key: Annotated[str | None, Header()] = None) -> Any:  # type: ignore[valid-type]
            raise NotImplementedError

        router.add_api_route(f"/r{i}", create, methods=["POST"], response_model=out)
        return

    def read(
        rid: str,
        offset: Annotated[int, Query(ge=0)] = 0,
        limit: Annotated[int, Query(ge=1, le=200)] = 50,
    ) -> Any:
        raise NotImplementedError

    router.add_api_route(f"/r{i}/{{rid}}", read, methods=["GET"], response_model=out)


def create_app() -> FastAPI:
    tables = [table(i) for i in range(TABLES)]
    outs = [response(i) for i in range(RESPONSES)]
    inputs = [body(i) for i in range(BODIES)]
    router = APIRouter(prefix="/v1", dependencies=[Depends(token)])
    for i in range(ROUTES):
        route(router, i, outs[i % RESPONSES], inputs[i] if i < BODIES else None)
    app = FastAPI(title="floor")
    app.include_router(router)
    app.state.tables = tables
    return app


if __name__ == "__main__":
    create_app()
