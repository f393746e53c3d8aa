"""The console's REST API (FastAPI): ``create_app(nav, settings)``."""

from app.api.app import create_app

__all__ = ["create_app"]
