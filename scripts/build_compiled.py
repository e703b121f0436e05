"""Build the compiled run engine (sim_worker/compiled.py) with mypyc, in place; `make compiled` runs this.

Does nothing when the manifest already names the current sources and every built module is there. Floating-point
contraction is turned off so that the C compiler never fuses a multiply and an add into one FMA, which rounds once
where Python rounds twice: the compiled modules must give the Python source's bits (docs/architecture.md
"Compiled engine").
"""

import json
import os
import shutil
import sys
import tempfile
from pathlib import Path

from sim_worker import compiled

ROOT = Path(__file__).resolve().parents[1]


def _put(built: Path, dest: Path) -> None:
    """Move a built module into the tree as a new file: a process that has the old one loaded keeps it intact."""
    part = dest.with_name(dest.name + ".part")
    shutil.copyfile(built, part)
    os.replace(part, dest)


def main() -> int:
    digests = compiled.source_digests()
    want = compiled.manifest_for(digests=digests)
    try:
        if json.loads(compiled.MANIFEST.read_text()) == want and not compiled.missing_builds():
            print("compiled run engine: up to date")
            return 0
    except (OSError, ValueError):
        pass
    compiled.MANIFEST.unlink(missing_ok=True)  # a build that fails half way leaves the source in use
    os.environ["CFLAGS"] = f"{os.environ.get('CFLAGS', '')} -ffp-contract=off".strip()

    from mypyc.build import mypycify  # the build's own dependency (mypy), not the runtime's
    from setuptools import setup

    paths = [str(compiled.source_path(m).relative_to(ROOT)) for m in compiled.MODULES]
    print(f"compiled run engine: building {len(paths)} modules with mypyc (about a minute)", flush=True)
    with tempfile.TemporaryDirectory(prefix="uavsim-mypyc-") as tmp, open(f"{tmp}/log", "w+") as log:
        os.chdir(ROOT)
        saved = os.dup(1), os.dup(2)
        os.dup2(log.fileno(), 1)  # the compiler's command lines and mypyc's progress: shown only on a failure
        os.dup2(log.fileno(), 2)
        built = False
        try:
            setup(
                name="uavsim-compiled-engine",
                packages=[],
                py_modules=[],
                ext_modules=mypycify(paths, opt_level="3", group_name=compiled.GROUP, target_dir=f"{tmp}/c"),
                script_args=["build_ext", "--build-temp", f"{tmp}/o", "--build-lib", f"{tmp}/lib"],
            )
            built = True
        finally:
            sys.stdout.flush()
            os.dup2(saved[0], 1)
            os.dup2(saved[1], 2)
            if not built:
                log.seek(0)
                print(log.read()[-20_000:], file=sys.stderr)
        for built_file in Path(tmp, "lib").rglob("*.so"):
            _put(built_file, ROOT / built_file.relative_to(Path(tmp, "lib")))
    shutil.rmtree(ROOT / "build", ignore_errors=True)
    if compiled.source_digests() != digests:
        print("compiled run engine: a source changed during the build; run it again", file=sys.stderr)
        return 1
    compiled.MANIFEST.write_text(json.dumps(want, indent=1, sort_keys=True) + "\n")
    print(f"compiled run engine: {len(paths)} modules built")
    return 0


if __name__ == "__main__":
    sys.exit(main())
