"""The API's routers, one per resource, and their dependencies."""
