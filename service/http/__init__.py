"""HTTP service of brdfdiff: FastAPI app (``/v1``), web viewer (``/``) and ``brdfdiff serve``.

Public API::

    create_app(settings=None, store=None) -> fastapi.FastAPI
    Settings (typed configuration, ``Settings.from_env()`` reads ``BRDFDIFF_*``)
"""

from .app import ApiError, create_app
from .settings import RESOLUTIONS, Settings

__all__ = ["create_app", "Settings", "RESOLUTIONS", "ApiError"]
