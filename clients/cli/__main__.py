"""``python -m clients.cli``: the ``slipevo`` app (``slipevo serve`` starts its worker so)."""

from clients.cli.main import app

app(prog_name="slipevo")
