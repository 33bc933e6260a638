"""The IDSICE REST API (FastAPI): routes under ``/api/v1``, 422 errors naming the field.

Public names: :data:`api_router`, :func:`install_error_handlers`, :func:`create_api_app`.
"""

from .app import create_api_app
from .errors import install_error_handlers
from .router import api_router

__all__ = ["api_router", "create_api_app", "install_error_handlers"]
