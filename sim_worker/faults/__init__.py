"""Faults as data (docs/domain.md §4-§6): the catalog and the injector that applies y_s = k y + d, u_m = k u_c + d."""

from sim_worker.faults.catalog import (
    CATALOG,
    CatalogEntry,
    ParamDef,
    allowed_channels,
    catalog_json,
    resolve_fault,
)
from sim_worker.faults.errors import FaultSpecError
from sim_worker.faults.injector import FaultInjector

__all__ = [
    "CATALOG",
    "CatalogEntry",
    "FaultInjector",
    "FaultSpecError",
    "ParamDef",
    "allowed_channels",
    "catalog_json",
    "resolve_fault",
]
