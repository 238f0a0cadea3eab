"""analysis layer (public names re-exported by cablerobot/__init__.py)."""

__all__: list[str] = []
