"""The fault x phase matrix reads in catalog order (rows) and flight order (columns), whatever order the runs
came in: the CLI's summary.json, the service's campaign report and the report documents all use it."""

from sim_worker.campaign.report import fault_phase_matrix
from sim_worker.faults.catalog import CATALOG
from sim_worker.specs.common import Outcome


def test_rows_in_catalog_order_and_columns_in_flight_order() -> None:
    ids = list(CATALOG)
    picked = [ids[-1], ids[0], ids[len(ids) // 2]]  # the last catalog entry first
    entries = [(f, p, Outcome.nominal) for f in picked for p in ("terminal", "glide", "level", "climb")]
    m = fault_phase_matrix([*entries, ("zz.unknown", "level", None)])
    assert list(m.worst) == [*sorted(picked, key=ids.index), "zz.unknown"]
    assert m.phases == ["climb", "level", "glide", "terminal"]
    assert all(list(row) == m.phases for f, row in m.worst.items() if f != "zz.unknown")
