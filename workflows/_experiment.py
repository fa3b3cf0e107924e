"""Measured packings in (a catalog with protocol "measured") and simulated packings out.

The file format, read by :func:`import_measured` and written by :func:`export_packings`: one row
per disk with columns ``trial, x, y, diameter`` (x from the left wall, y up from the floor), as
CSV with a header line or as NPZ with arrays of those names.
"""

from __future__ import annotations

import math
import os
import shutil
import time
import warnings
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from mspackings.enumerate import Scene, relax
from mspackings.graphs import SAME_MICROSTATE, contacts_key, distance
from mspackings.stability import analyze

from ._provenance import identity_settings, versions
from ._catalog import Catalog
from ._protocols import ProtocolSpec, register
from ._store import CatalogStore, StoreError, check_store_path, open_catalog

__all__ = ["import_measured", "export_packings", "read_packings", "ImportResult", "UNUSABLE",
           "COLUMNS", "OVERLAP_TOLERANCE", "DIAMETER_TOLERANCE", "REASONS"]


def _measured_arrays(n: int, settings) -> dict:
    """What an imported catalog stores beside the common arrays: each trial's label in the
    file, and each microstate relaxed in the model (stable, positions, spectrum)."""
    nan = float("nan")
    return {"trials/label": ((), "int64", -1, None),
            "states/model_stable": ((), "bool", False, None),
            "states/model_positions": ((n, 2), "float64", nan, None),
            "states/model_eigenvalues": ((2 * n,), "float64", nan, None)}


#: Measured catalogs are imported, not sampled: no settings object and no plan.
MEASURED = register(ProtocolSpec("measured", None, None, _measured_arrays))

COLUMNS = ("trial", "x", "y", "diameter")
#: ``trials/state`` of a trial whose rows could not be used.
UNUSABLE = -3
#: Defaults: relative overlap 1 - r / sigma_ij beyond which rows are refused; relative
#: deviation of a diameter from its species'.
OVERLAP_TOLERANCE = 0.05
DIAMETER_TOLERANCE = 0.05
REASONS = ("disks", "nan", "diameter", "outside", "overlap")


@dataclass(frozen=True)
class ImportResult:
    """What an import kept and skipped."""

    store: str
    trials_read: int
    trials_kept: int
    n_states: int
    skipped: dict = field(default_factory=dict)  # reason -> number of trials
    skipped_trials: dict = field(default_factory=dict)  # reason -> file trial labels
    model_stable: int = 0

    def to_dict(self) -> dict:
        return {"store": self.store, "trials_read": self.trials_read,
                "trials_kept": self.trials_kept, "n_states": self.n_states,
                "skipped": dict(self.skipped), "model_stable": self.model_stable}


def read_packings(path) -> dict:
    """The columns of a packing file (CSV with a header, or NPZ) as float arrays.

    The dict also holds ``source``, the file's name.

    Raises
    ------
    ValueError
        One line naming the file and what is wrong with it.
    """
    p = Path(path)
    if not p.is_file():
        raise ValueError(f"file {str(p)!r} does not exist or is not a file")
    try:
        if p.suffix.lower() == ".npz":
            with np.load(p, allow_pickle=False) as data:
                cols = {k: np.asarray(data[k], dtype=np.float64).ravel()
                        for k in COLUMNS if k in data.files}
        else:
            with open(p, encoding="utf-8") as fh:
                header = [h.strip().lower() for h in fh.readline().split(",")]
            missing = [c for c in COLUMNS if c not in header]
            if missing:
                raise ValueError(f"file {str(p)!r}: the header has no column {', '.join(missing)} "
                                 f"(it needs {', '.join(COLUMNS)})")
            with warnings.catch_warnings():  # an empty table is reported below, not warned
                warnings.simplefilter("ignore", UserWarning)
                table = np.loadtxt(p, delimiter=",", skiprows=1, ndmin=2,
                                   usecols=[header.index(c) for c in COLUMNS])
            cols = {c: table[:, k] for k, c in enumerate(COLUMNS)}
    except ValueError as exc:
        msg = str(exc).splitlines()[0] if str(exc) else type(exc).__name__
        raise ValueError(msg if msg.startswith("file ") else f"file {str(p)!r}: {msg}") from None
    except (OSError, KeyError) as exc:
        raise ValueError(f"file {str(p)!r} cannot be read: {exc}") from None
    missing = [c for c in COLUMNS if c not in cols]
    if missing:
        raise ValueError(f"file {str(p)!r} has no array {', '.join(missing)} (it needs "
                         f"{', '.join(COLUMNS)})")
    if len({v.size for v in cols.values()}) != 1:
        raise ValueError(f"file {str(p)!r}: the columns have different lengths")
    trial = cols["trial"]
    if trial.size == 0:
        raise ValueError(f"file {str(p)!r} has no rows")
    if not np.all(np.isfinite(trial)) or np.any(trial != np.round(trial)):
        raise ValueError(f"file {str(p)!r}: trial must be an integer in every row")
    return {**cols, "source": p.name}


def _check_trial(scene, xy, d, overlap_tol, diameter_tol):
    """(reason or None, positions in the scene's disk order)."""
    if xy.shape[0] != scene.n:
        return "disks", None
    if not (np.all(np.isfinite(xy)) and np.all(np.isfinite(d))):
        return "nan", None
    small = np.abs(d - 1.0) <= diameter_tol
    large = np.abs(d - scene.ratio) <= diameter_tol * scene.ratio
    if scene.ratio == 1.0:
        large[:] = False
    if not np.all(small | large) or int(small.sum()) != scene.n_small:
        return "diameter", None
    order = np.concatenate([np.flatnonzero(small), np.flatnonzero(~small)])
    pos = np.ascontiguousarray(xy[order])
    a = 0.5 * scene.diameters
    slack = overlap_tol * a
    if np.any(scene.cell.wall_gaps(pos) < (a - slack)[:, None]):
        return "outside", None
    sig = a[:, None] + a[None, :]
    r = np.sqrt(((pos[:, None, :] - pos[None, :, :]) ** 2).sum(axis=2))
    np.fill_diagonal(r, np.inf)
    if np.any(r < (1.0 - overlap_tol) * sig):
        return "overlap", None
    return None, pos


def _sorted_heights(scene, pos):
    """Heights sorted within each species: ``||h(a) - h(b)|| <= Delta R`` for any swap or mirror."""
    return np.concatenate([np.sort(pos[scene.species == s, 1]) for s in (0, 1)])


def import_measured(file, store, scene: Scene, *, length_unit: str = "sigma",
                    small_diameter: float | None = None, same_microstate: float = SAME_MICROSTATE,
                    mirror: bool = True, overlap_tolerance: float = OVERLAP_TOLERANCE,
                    diameter_tolerance: float = DIAMETER_TOLERANCE) -> ImportResult:
    """Build a catalog (protocol "measured") from tracked positions.

    Microstates are identified by Delta R < ``same_microstate`` over all n disks, minimised over
    swaps of equal disks and (with ``mirror``) the mirror image; a trial joins the lowest-numbered
    microstate whose *first* packing is that close, else it founds a new one. Trials whose rows
    cannot be used get state -3 (``UNUSABLE``) and are reported by reason. Each microstate's
    first packing is also relaxed in the model (``states/model_*``).

    Parameters
    ----------
    file : str, path-like or dict
        CSV or NPZ with columns trial, x, y, diameter (see the module text), or the dict of
        columns :func:`read_packings` returned for it.
    store : str or path-like
        A new store directory (an existing store is refused, never changed).
    scene : Scene
        The cell, in sigma_s.
    length_unit : {"sigma", "mm"}
        Unit of the file's lengths; "mm" divides them by ``small_diameter``.
    small_diameter : float, optional
        sigma_s in millimetres; required with ``length_unit="mm"``.
    same_microstate : float
        Delta R*.
    mirror : bool
        Identify mirror images.
    overlap_tolerance : float
        Largest relative overlap (with a disk or a wall) accepted.
    diameter_tolerance : float
        Largest relative deviation of a measured diameter from its species'.

    Returns
    -------
    ImportResult
    """
    if length_unit not in ("sigma", "mm"):
        raise ValueError(f"length_unit must be 'sigma' or 'mm', got {length_unit!r}")
    if scene.boundary != "walls":
        raise ValueError(f"scene: measured catalogs are imported in the walled cell "
                         f"(boundary 'walls'), got boundary {scene.boundary!r}")
    if length_unit == "mm":
        if small_diameter is None or isinstance(small_diameter, bool) or not (
                isinstance(small_diameter, (int, float)) and 0 < small_diameter < math.inf):
            raise ValueError(f"small_diameter must be a positive number of mm with length unit "
                             f"mm, got {small_diameter!r}")
    for name, value, high in (("same_microstate", same_microstate, math.inf),
                              ("overlap_tolerance", overlap_tolerance, 1.0),
                              ("diameter_tolerance", diameter_tolerance, 0.5)):
        if isinstance(value, bool) or not isinstance(value, (int, float)) or not 0 < value < high:
            raise ValueError(f"{name} must be a number in (0, {high:g}), got {value!r}")
    path = check_store_path(store)
    if path.exists() and any(path.iterdir()):
        raise StoreError(f"store {str(path)!r} exists; import builds a new store")
    cols = file if isinstance(file, dict) else read_packings(file)
    source = cols.get("source")
    t_start = time.perf_counter()
    unit = small_diameter if length_unit == "mm" else 1.0
    xy = np.stack([cols["x"], cols["y"]], axis=1) / unit
    d = cols["diameter"] / unit
    labels, inverse = np.unique(cols["trial"].astype(np.int64), return_inverse=True)
    rows_of = np.split(np.argsort(inverse, kind="stable"),
                       np.cumsum(np.bincount(inverse, minlength=labels.size))[:-1])

    state = np.full(labels.size, UNUSABLE, dtype=np.int32)
    dist = np.full(labels.size, np.nan)
    firsts, first_trial = [], []
    heights = np.empty((0, scene.n))  # sorted heights of each microstate's first packing
    skipped = {r: [] for r in REASONS}
    none = np.zeros(scene.n, dtype=bool)
    for t, rows in enumerate(rows_of):
        reason, pos = _check_trial(scene, xy[rows], d[rows], overlap_tolerance,
                                   diameter_tolerance)
        if reason is not None:
            skipped[reason].append(int(labels[t]))
            continue
        h = _sorted_heights(scene, pos)
        found = -1
        if firsts:
            near = np.flatnonzero(np.sqrt(((heights - h) ** 2).sum(axis=1)) < same_microstate)
            for s in near:
                dr = distance(scene, firsts[s], pos, rattlers_a=none, rattlers_b=none,
                              mirror=mirror)
                if dr < same_microstate:
                    found, dist[t] = int(s), dr
                    break
        if found < 0:
            found = len(firsts)
            firsts.append(pos)
            heights = np.vstack([heights, h])
            first_trial.append(t)
            dist[t] = 0.0
        state[t] = found

    n_states = len(firsts)
    model = [_model(scene, p, mirror) for p in firsts]
    kept = int((state >= 0).sum())
    attrs = {
        "scene": scene.to_dict(),
        "protocol": {"name": "measured", "source": source,
                     "length_unit": length_unit, "small_diameter": small_diameter,
                     "overlap_tolerance": overlap_tolerance,
                     "diameter_tolerance": diameter_tolerance},
        "seed": None, "saturation_factor": None, "saturated": None,
        "identity": {**identity_settings(mirror), "same_microstate": same_microstate,
                     "measured": "Delta R over all disks; states/eigenvalues NaN, the model's in "
                                 "states/model_eigenvalues"},
        "versions": versions(),
        "identity_disagreements": {"count": 0, "trials": []},
        "spread_violations": {"count": 0, "trials": []},
        "import": {"trials_read": int(labels.size), "trials_kept": kept,
                   "skipped": {r: len(v) for r, v in skipped.items() if v},
                   "skipped_trials": {r: v[:1000] for r, v in skipped.items() if v}},
    }
    catalog = Catalog.from_arrays(  # measured: Delta R over all disks, no spectra
        scene, positions=np.reshape(firsts, (n_states, scene.n, 2)),
        rattlers=np.zeros((n_states, scene.n), dtype=bool),
        eigenvalues=np.full((n_states, 2 * scene.n), np.nan), first_trial=first_trial,
        graph_key=[m[3] for m in model], trial_state=state, trial_distance=dist, mirror=mirror)
    building = path.parent / f".{path.name}.creating-{os.getpid()}"
    shutil.rmtree(building, ignore_errors=True)
    building.parent.mkdir(parents=True, exist_ok=True)
    writer = CatalogStore.create(building, scene.n, attrs, MEASURED.arrays(scene.n, None))
    writer.write_columns({
        "trials/label": labels,
        "states/model_stable": np.array([m[0] for m in model], dtype=bool),
        "states/model_positions": np.array([m[1] for m in model]).reshape(n_states, scene.n, 2),
        "states/model_eigenvalues": np.array([m[2] for m in model]).reshape(n_states, 2 * scene.n)})
    last_new = int(first_trial[-1]) if first_trial else -1
    writer.commit(catalog, {"last_new_trial": last_new}, time.perf_counter() - t_start)
    if path.is_dir():
        path.rmdir()
    os.rename(building, path)
    return ImportResult(str(path), int(labels.size), kept, n_states,
                        {r: len(v) for r, v in skipped.items() if v},
                        {r: v for r, v in skipped.items() if v},
                        int(sum(m[0] for m in model)))


def _model(scene, pos, mirror):
    """The measured packing relaxed in the model: (stable, positions, eigenvalues, key)."""
    res = relax(scene, pos)
    lam = np.full(2 * scene.n, np.nan)
    if not res.converged:
        return False, res.positions, lam, ""
    a = analyze(scene, res.positions)
    if not a.stable:
        return False, res.positions, lam, ""
    lam[:a.eigenvalues.size] = a.eigenvalues
    return True, res.positions, lam, contacts_key(scene.species, a.rattlers, a.pair_contacts,
                                                  a.wall_contacts, mirror=mirror,
                                                  wall_names=a.wall_names)


def export_packings(store, file, *, position_noise: float = 0.0, seed: int = 0) -> int:
    """Write one packing per MS trial of a simulated catalog, in the import format.

    Each MS trial's row block is its state's first packing, the disks in a shuffled order and,
    with ``position_noise``, Gaussian noise of that many sigma_s on every coordinate (the
    paper's tracking error is about 6e-6). The store is only read. Trials that are not MS have
    no packing in a catalog and are left out.

    Parameters
    ----------
    store : str or path-like
        A simulated catalog.
    file : str or path-like
        Output, CSV (``.csv``) or NPZ (``.npz``).
    position_noise : float
        Standard deviation of the noise, sigma_s (>= 0).
    seed : int
        Seed of the shuffles and the noise.

    Returns
    -------
    int
        The number of trials written.
    """
    if isinstance(position_noise, bool) or not isinstance(position_noise, (int, float)) \
            or not 0 <= position_noise < math.inf:
        raise ValueError(f"position_noise must be a finite number >= 0, got {position_noise!r}")
    if isinstance(seed, bool) or not isinstance(seed, int) or seed < 0:
        raise ValueError(f"seed must be an integer >= 0, got {seed!r}")
    out = Path(file)
    if out.suffix.lower() not in (".csv", ".npz"):
        raise ValueError(f"file {str(out)!r} must end in .csv or .npz")
    if not out.parent.is_dir():
        raise ValueError(f"file {str(out)!r}: the directory {str(out.parent)!r} does not exist")
    if out.is_dir():
        raise ValueError(f"file {str(out)!r} is a directory")
    cat = open_catalog(store)
    if cat.attrs["protocol"].get("name") == "measured":
        raise StoreError(f"store {str(store)!r} holds measured packings; export writes "
                         f"simulated ones")
    scene = Scene.from_dict(cat.attrs["scene"])
    trials = np.flatnonzero(cat.trials["state"] >= 0)
    n = scene.n
    rng = np.random.default_rng(seed)
    order = np.argsort(rng.random((trials.size, n)), axis=1)
    pos = cat.states["positions"][cat.trials["state"][trials]]  # (T, n, 2)
    pos = np.take_along_axis(pos, order[:, :, None], axis=1)
    if position_noise > 0:
        pos = pos + rng.normal(0.0, position_noise, size=pos.shape)
    diam = scene.diameters[order]
    table = {"trial": np.repeat(trials, n), "x": pos[:, :, 0].ravel(), "y": pos[:, :, 1].ravel(),
             "diameter": diam.ravel()}
    if out.suffix.lower() == ".npz":
        np.savez(out, **table)
    else:
        with open(out, "w", encoding="utf-8") as fh:
            fh.write(",".join(COLUMNS) + "\n")
            np.savetxt(fh, np.column_stack([table[c] for c in COLUMNS]),
                       fmt=["%d", "%.17g", "%.17g", "%.17g"], delimiter=",")
    return int(trials.size)

