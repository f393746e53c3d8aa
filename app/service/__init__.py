"""The operator console service: the stack in threads, the REST API on uvicorn and the Viser scene."""

from app.service.frames import FrameCache
from app.service.server import Service
from app.service.settings import TOKEN_ENV, ServiceSettings

__all__ = ["TOKEN_ENV", "FrameCache", "Service", "ServiceSettings"]
