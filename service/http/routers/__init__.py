"""The HTTP routers, one module per resource; ``create_app`` includes :data:`ROUTERS`.

To add an endpoint: a route in the router of its resource (or a new module with a
``router = APIRouter(...)`` and one line in :data:`ROUTERS`), taking what it needs through
the dependencies of :mod:`brdfdiff.http.deps`.
"""

from . import brdfs, compare, materials, pixels, render, service, tables

#: Included in this order (it is the order of the OpenAPI document).
ROUTERS = (service.router, tables.router, materials.router, brdfs.router,
           pixels.router,  # before compare: /v1/results/{id}/pixels is not an {image}
           compare.router, render.router)

__all__ = ["ROUTERS"]
