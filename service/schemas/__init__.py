"""The API's pydantic schemas, one family per resource (``XCreate`` in, ``XPublic`` out)."""
