"""The recordings of a job: ``data.path`` (one) or ``data.paths`` (several: files, globs, or
entries with their own settings), each with its static trial, marker set and hierarchy.

``data.paths`` entries are paths or glob patterns (``/lab/s01/*.c3d``), or mappings with a
``path`` (or pattern) and any of ``static``, ``functional``, ``up``, ``first_frame``, ``last_frame``, ``scale``,
``feet_flat``, ``standing``, ``register``, ``markerset`` and ``markers`` (a hierarchy: a name from ``conf/markers``, a YAML file
with ``levels``, or the levels themselves); what an entry does not give comes from the job's
``data``, ``model.markerset`` and ``markers``. Each file is read by its extension (.c3d, .trc).

Static trials: an entry's own ``static`` first; else ``data.static``: one file serves every
recording, several (a list or a pattern) are matched to each recording by folder, and within the
folder by the longest common beginning of the file names (``subject02_static.trc`` for
``subject02_running.trc``). Static trials that a pattern of ``data.paths`` also matches are not
tracked as motions. Without a static trial the recording's own first frames are used.
"""

from __future__ import annotations

import glob
import logging
import os
from dataclasses import dataclass, replace
from pathlib import Path

import yaml

from .config import DataConf, TrackConf

__all__ = ["Recording", "recordings_from_config", "match_static", "hierarchy_levels", "levels_seen_in", "RECORDING_KEYS"]

log = logging.getLogger("mdcwarp")

OWN_DATA_KEYS = ("functional", "up", "first_frame", "last_frame", "scale", "feet_flat", "standing", "register")
"""The ``data`` settings a ``data.paths`` entry may override for its recording."""
RECORDING_KEYS = ("path", "static", *OWN_DATA_KEYS, "markerset", "markers")
"""What a ``data.paths`` entry may set for its recording."""

FILE_KINDS = {".c3d": "c3d", ".trc": "trc"}

MARKERS_CONF = Path(__file__).resolve().parents[2] / "conf" / "markers"
"""Where hierarchies named by ``markers: NAME`` are found (the project's ``conf/markers``)."""


@dataclass
class Recording:
    """One marker file of a job: how to read it (``data``: the job's data settings with this file's
    path, static trial and frames), its marker set, its hierarchy, and a short ``label``."""

    data: DataConf
    markerset: str
    levels: list
    label: str


def _expand(pattern: str, what: str) -> list[str]:
    """The files a glob pattern matches (sorted), or the path itself when it has no wildcard."""
    pattern = os.path.expanduser(str(pattern))
    if glob.has_magic(pattern):
        hits = sorted(glob.glob(pattern))
        if not hits:
            raise FileNotFoundError(f"{what}={pattern!r} matches no file")
        return hits
    return [pattern]


def match_static(path: str, statics: list[str]) -> str:
    """The static trial of recording ``path`` among ``statics``: those in its folder, and of those
    the one whose file name begins most like the recording's."""
    folder = Path(path).resolve().parent
    here = [s for s in statics if Path(s).resolve().parent == folder]
    if not here:
        raise ValueError(f"none of the static trials of data.static is in the folder of {path}: give that entry of "
                         "data.paths its own static")
    if len(here) == 1:
        return here[0]
    name = Path(path).name
    common = [len(os.path.commonprefix([Path(s).name, name])) for s in here]
    best = [s for s, c in zip(here, common) if c == max(common)]
    if len(best) > 1:
        raise ValueError(f"static trials {best} match {path} equally well: give that entry of data.paths its own static")
    return best[0]


def hierarchy_levels(markers) -> list[list[str]]:
    """A hierarchy from a name in ``conf/markers`` (``full41_flat``), a YAML file with ``levels``,
    or the levels themselves (a list of lists of labels)."""
    if isinstance(markers, str):
        p = Path(markers)
        if p.suffix.lower() not in (".yaml", ".yml"):
            p = MARKERS_CONF / f"{markers}.yaml"
        if not p.is_file():
            known = ", ".join(sorted(q.stem for q in MARKERS_CONF.glob("*.yaml")))
            raise FileNotFoundError(f"hierarchy {markers!r}: no file {p} (name one of {known}, or give a YAML file with levels)")
        levels = (yaml.safe_load(p.read_text()) or {}).get("levels")
        if not levels:
            raise ValueError(f"hierarchy file {p} has no 'levels' list")
    else:
        levels = markers
    return [[str(m) for m in lv] for lv in levels]


def _labels(paths: list[str]) -> list[str]:
    """Short names of the recordings: the file stems, with their folder where stems repeat."""
    stems = [Path(p).stem for p in paths]
    labels = [f"{Path(p).parent.name}/{s}" if stems.count(s) > 1 else s for p, s in zip(paths, stems)]
    seen: dict[str, int] = {}
    for i, lb in enumerate(labels):  # the same file listed twice: numbered
        seen[lb] = seen.get(lb, 0) + 1
        if seen[lb] > 1:
            labels[i] = f"{lb}#{seen[lb]}"
    return labels


def recordings_from_config(cfg: TrackConf) -> list[Recording]:
    """The job's recordings in order (one for ``data.path`` or synthetic data)."""
    dc, mc = cfg.data, cfg.model
    levels = [list(lv) for lv in cfg.markers.levels]
    several_statics = isinstance(dc.static, (list, tuple)) or (isinstance(dc.static, str) and glob.has_magic(dc.static))
    if dc.paths is None:
        if several_statics:
            raise ValueError("data.static names several files, for data.paths: with one recording give one static trial")
        return [Recording(dc, mc.markerset, levels, Path(dc.path).stem if dc.path else dc.kind)]
    if dc.kind not in FILE_KINDS.values():
        raise ValueError(f"data.paths lists marker files but data={dc.kind} generates its motion: add data=c3d or "
                         "data=trc (each file is then read by its extension)")
    if dc.path:
        raise ValueError("give data.path (one recording) or data.paths (several), not both")
    statics = None
    if dc.static is not None:
        statics = [h for s in ([dc.static] if isinstance(dc.static, str) else list(dc.static))
                   for h in _expand(s, "data.static")]
    entries = [dc.paths] if isinstance(dc.paths, str) else list(dc.paths)
    if not entries:
        raise ValueError("data.paths is empty: list marker files or glob patterns")
    specs = []
    for e in entries:
        spec = {"path": e} if isinstance(e, str) else dict(e)
        unknown = sorted(set(spec) - set(RECORDING_KEYS))
        if unknown or "path" not in spec:
            raise ValueError(f"data.paths entry {e!r}: {'unknown key(s) ' + ', '.join(unknown) if unknown else 'no path'} "
                             f"(an entry may set {', '.join(RECORDING_KEYS)})")
        for path in _expand(spec["path"], "data.paths"):
            if statics and any(os.path.realpath(path) == os.path.realpath(s) for s in statics):
                continue  # a static trial the pattern also matched: fitted on, not tracked
            specs.append((path, spec))
    if not specs:
        raise ValueError("data.paths matches only static trials: nothing to track")
    out = []
    for (path, spec), label in zip(specs, _labels([p for p, _ in specs])):
        kind = FILE_KINDS.get(Path(path).suffix.lower())
        if kind is None:
            raise ValueError(f"{path}: data.paths reads .c3d and .trc files (by extension)")
        static = spec.get("static")
        if static is None and statics:
            static = statics[0] if len(statics) == 1 else match_static(path, statics)
        own = {k: spec[k] for k in OWN_DATA_KEYS if k in spec}
        d = replace(dc, kind=kind, path=path, paths=None, static=static, **own)
        lv = hierarchy_levels(spec["markers"]) if "markers" in spec else levels
        out.append(Recording(d, str(spec.get("markerset", mc.markerset)), lv, label))
    return out


def levels_seen_in(levels: list, data, model_markers) -> list:
    """The hierarchy without the model's markers that a recording never sees (absent from its
    file, or without one valid sample): each is named in a WARNING and left out, as a gap the whole
    trial long would be; a level left empty goes. A lab's hierarchy thus runs on a session that
    lost a marker. A label the model does not have stays (the reconstruction's check names it: a
    typo is an error). Raises ValueError when no marker of the hierarchy is seen."""
    seen = data.seen
    known = set(model_markers)
    out = []
    for k, lev in enumerate(levels, 1):
        gone = [m for m in lev if m in known and m not in seen]
        if gone:
            log.warning("level %d: marker(s) %s never seen in %s: left out of the hierarchy", k, gone,
                        data.source or "the data")
        if len(gone) < len(lev):
            out.append([m for m in lev if m not in gone])
        elif lev:
            log.warning("level %d has no marker left: dropped", k)
    if not out:
        raise ValueError(f"no marker of the hierarchy is seen in {data.source or 'the data'}: check the labels "
                         f"(the file has {sorted(seen)}) or use markers=all")
    return out
