"""A diagnoser: the fault-free calibration plus the trained classifier, in one skops file (docs/diagnosis.md §3.3).

The file is a skops archive (never pickle: a shared model file cannot run code when it is opened). Loading
checks it is one, that it holds only the types a diagnoser is made of, and that its format and feature list
are the ones this code computes; anything else is refused with `DiagnoserFileError` naming the problem.
The archive is written with fixed member timestamps, so the same training data give the same bytes.
"""

from __future__ import annotations

import io
import json
import zipfile
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from sim_worker.diagnosis.calibration import Calibration
from sim_worker.diagnosis.features import FEATURE_NAMES

FORMAT = "uavsim-diagnoser/1"
# What a diagnoser file may contain besides builtins and numpy arrays (checked before anything is built).
TRUSTED_TYPES: tuple[str, ...] = (
    "sklearn.ensemble._forest.ExtraTreesClassifier",
    "sklearn.ensemble._forest.RandomForestClassifier",
    "sklearn.tree._classes.DecisionTreeClassifier",
    "sklearn.tree._classes.ExtraTreeClassifier",
    "sklearn.tree._tree.Tree",
    "numpy.dtype",
    "numpy.ndarray",
    "builtins.slice",
)
_FIXED_ZIP_TIME = (1980, 1, 1, 0, 0, 0)


class DiagnoserFileError(ValueError):
    """A model file that is not a diagnoser this code can use."""


@dataclass
class Diagnoser:
    """Calibration + classifier + what they were made from."""

    calibration: Calibration
    classifier: Any | None  # a fitted scikit-learn classifier over FEATURE_NAMES, or None: rules only
    name: str = "rules"
    meta: dict[str, Any] = field(default_factory=dict)

    @property
    def classes(self) -> list[str]:
        """The modes the classifier knows."""
        return [str(c) for c in self.classifier.classes_] if self.classifier is not None else []

    def predict_proba(self, vector: np.ndarray) -> dict[str, float]:
        """Mode probabilities of one feature vector (empty without a classifier).

        The forest's answer is the mean of its trees' class frequencies at the vector's leaves; it is computed
        here tree by tree rather than through scikit-learn's parallel machinery, which costs 0.2 ms a tree for
        one sample (equal to `predict_proba` within 1e-12: tests/test_diagnosis.py)."""
        clf = self.classifier
        if clf is None:
            return {}
        x = np.asarray(vector, dtype=np.float32).reshape(1, -1)
        k = int(clf.n_classes_)
        acc = np.zeros(k)
        for tree in clf.estimators_:
            leaf = tree.tree_.predict(x)[0, :k]
            total = float(leaf.sum())
            acc += leaf / (total if total > 0 else 1.0)
        acc /= len(clf.estimators_)
        return {c: float(v) for c, v in zip(self.classes, acc, strict=True)}

    # ------------------------------------------------------------------------------------------- files
    def to_bytes(self) -> bytes:
        """The skops archive, byte-identical for identical content."""
        import skops.io as sio

        payload = {
            "format": FORMAT,
            "name": self.name,
            "features": list(FEATURE_NAMES),
            "calibration": json.dumps(self.calibration.as_json(), sort_keys=True),
            "meta": json.dumps(self.meta, sort_keys=True, default=str),
            "classifier": self.classifier,
        }
        return _normalised_zip(sio.dumps(payload, compression=zipfile.ZIP_DEFLATED))

    def save(self, path: str | Path) -> None:
        """Write the archive (atomically)."""
        p = Path(path)
        tmp = p.with_suffix(p.suffix + ".tmp")
        tmp.write_bytes(self.to_bytes())
        tmp.replace(p)

    @classmethod
    def from_bytes(cls, data: bytes, *, source: str = "model") -> Diagnoser:
        """Load and check an archive."""
        import skops.io as sio

        if not zipfile.is_zipfile(io.BytesIO(data)):
            raise DiagnoserFileError(f"{source}: not a skops diagnoser file (not a zip archive)")
        try:
            untrusted = sio.get_untrusted_types(data=data)
        except Exception as exc:  # a zip that is not a skops archive
            raise DiagnoserFileError(f"{source}: not a skops diagnoser file ({type(exc).__name__}: {exc})") from exc
        unexpected = sorted(set(untrusted) - set(TRUSTED_TYPES))
        if unexpected:
            raise DiagnoserFileError(
                f"{source}: refused, it holds types a diagnoser never has: {', '.join(unexpected)}"
            )
        try:
            payload = sio.loads(data, trusted=list(untrusted))
        except Exception as exc:
            raise DiagnoserFileError(f"{source}: unreadable skops file ({type(exc).__name__}: {exc})") from exc
        if not isinstance(payload, dict) or payload.get("format") != FORMAT:
            got = payload.get("format") if isinstance(payload, dict) else type(payload).__name__
            raise DiagnoserFileError(f"{source}: format {got!r} is not {FORMAT!r}")
        if list(payload.get("features", [])) != list(FEATURE_NAMES):
            raise DiagnoserFileError(f"{source}: made for another feature list (retrain it with this version)")
        try:
            calibration = Calibration.from_json(json.loads(payload["calibration"]))
            meta = json.loads(payload.get("meta", "{}"))
        except (KeyError, ValueError, TypeError) as exc:
            raise DiagnoserFileError(f"{source}: damaged calibration ({exc})") from exc
        return cls(
            calibration=calibration, classifier=payload.get("classifier"), name=str(payload.get("name")), meta=meta
        )

    @classmethod
    def load(cls, path: str | Path) -> Diagnoser:
        """Load and check a diagnoser file."""
        p = Path(path)
        try:
            data = p.read_bytes()
        except OSError as exc:
            raise DiagnoserFileError(f"{p}: {exc.strerror or exc}") from exc
        return cls.from_bytes(data, source=str(p))


def _normalised_zip(data: bytes) -> bytes:
    """The same archive made reproducible: skops numbers its objects (and names its array members) by their
    memory address, so the ids are renumbered in schema order, and the members get fixed timestamps."""
    src = zipfile.ZipFile(io.BytesIO(data))
    schema = json.loads(src.read("schema.json"))
    ids: dict[int, int] = {}

    def walk(node: Any) -> None:
        if isinstance(node, dict):
            if isinstance(node.get("__id__"), int):
                ids.setdefault(node["__id__"], len(ids) + 1)
            for value in node.values():
                walk(value)
        elif isinstance(node, list):
            for value in node:
                walk(value)

    walk(schema)
    renamed: dict[str, str] = {}

    def rewrite(node: Any) -> Any:
        if isinstance(node, dict):
            out = {k: rewrite(v) for k, v in node.items()}
            if isinstance(out.get("__id__"), int):
                out["__id__"] = ids[out["__id__"]]
            f = out.get("file")
            if isinstance(f, str) and f.endswith(".npy") and f[:-4].isdigit():
                new = renamed.setdefault(f, f"{ids.get(int(f[:-4]), len(ids) + len(renamed) + 1)}.npy")
                out["file"] = new
            return out
        if isinstance(node, list):
            return [rewrite(v) for v in node]
        return node

    schema = rewrite(schema)
    members = {"schema.json": json.dumps(schema, indent=2, sort_keys=False).encode()}
    for info in src.infolist():
        if info.filename != "schema.json":
            members[renamed.get(info.filename, info.filename)] = src.read(info.filename)
    out = io.BytesIO()
    with zipfile.ZipFile(out, "w") as dst:
        for name in sorted(members):
            fixed = zipfile.ZipInfo(name, date_time=_FIXED_ZIP_TIME)
            fixed.compress_type = zipfile.ZIP_DEFLATED
            fixed.external_attr = 0o644 << 16
            dst.writestr(fixed, members[name], compresslevel=9)
    return out.getvalue()
