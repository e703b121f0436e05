"""coyote.parm and the SIM_* names the ArduPilot link sets are ArduPlane's current parameter names."""

from pathlib import Path

from sim_worker.faults.catalog import CATALOG
from sim_worker.hil.ardupilot_params import params_of

EXAMPLES = Path(__file__).resolve().parents[2] / "examples"
RELEASES = {"4.6", "4.7"}


def _list() -> dict[str, set[str]]:
    out: dict[str, set[str]] = {}
    for line in (EXAMPLES / "ardupilot" / "arduplane-params.txt").read_text().splitlines():
        line = line.split("#", 1)[0].strip()
        if line:
            name, releases, source = line.split()
            assert source.endswith(".cpp"), line
            out[name] = set(releases.split(","))
    return out


def test_coyote_parm_uses_current_arduplane_names() -> None:
    known = _list()
    assert known and all(r <= RELEASES for r in known.values())
    names = []
    for raw in (EXAMPLES / "ardupilot" / "coyote.parm").read_text().splitlines():
        line = raw.split("#", 1)[0].strip()
        if line:
            name, value = line.split()[:2]
            float(value)
            names.append(name)
    assert len(names) == len(set(names)), "a parameter set twice"
    unknown = [n for n in names if n not in known]
    assert not unknown, f"not ArduPlane parameters (or not in arduplane-params.txt): {unknown}"
    assert "ALT_HOLD_RTL" not in names and "RTL_ALTITUDE" in names  # gone in 4.6 / its replacement (m)
    for release in sorted(RELEASES):  # every release finds the arming-check switch and all the rest
        missing = [n for n in names if release not in known[n]]
        assert missing in ([], ["ARMING_CHECK"], ["ARMING_SKIPCHK"]), (release, missing)


def test_the_links_sim_parameters_are_listed() -> None:
    known = _list()
    used = {n for fid in CATALOG for n in params_of(fid)}
    assert used and used <= set(known), used - set(known)
    assert all(known[n] == RELEASES for n in used)
