"""Expand a job's config into the trial axis: one batch covers the cartesian product of all swept
values (gains, orderings and groupings of the marker subsets, model scalings, noise seeds).

Model variants (scalings) and data items (seeds) are built once each and shared by the trials
that use them, so a sweep of 64 gain pairs runs one model and one data item in 64 trials.
"""

from __future__ import annotations

import itertools
from collections.abc import Sequence
from dataclasses import asdict

import numpy as np

from ..control.tasks import TaskSpec
from ..sim.settings import Trial
from .config import GainsConf, SweepConf

__all__ = ["hierarchy_label", "ordered_partitions", "hierarchies", "expand_trials"]


def hierarchy_label(levels: Sequence[Sequence[str]]) -> str:
    """'{RSHO,LWRA}>{LELB,RWRA}' (highest level first): ``TaskSpec.label``'s spelling."""
    return TaskSpec(levels=[list(lv) for lv in levels]).label


def _set_partitions(items: list):
    if not items:
        yield []
        return
    first, rest = items[0], items[1:]
    for part in _set_partitions(rest):
        for i in range(len(part)):
            yield part[:i] + [[first] + part[i]] + part[i + 1:]
        yield [[first]] + part


def ordered_partitions(markers: Sequence[str]) -> list[list[list[str]]]:
    """Every way to group ``markers`` into subsets and order the subsets (75 for 4 markers)."""
    out = []
    for part in _set_partitions(list(markers)):
        for perm in itertools.permutations(part):
            out.append([list(b) for b in perm])
    return out


def hierarchies(levels: list[list[str]], sweep: dict) -> list[list[list[str]]]:
    """The hierarchies a job runs: the configured one, or those the sweep asks for."""
    out = []
    if sweep.get("orderings"):
        if sweep["orderings"] != "permutations":
            raise ValueError(f"sweep.orderings={sweep['orderings']!r}: use 'permutations'")
        out += [list(p) for p in itertools.permutations(levels)]
    if sweep.get("groupings"):
        if sweep["groupings"] != "ordered_partitions":
            raise ValueError(f"sweep.groupings={sweep['groupings']!r}: use 'ordered_partitions'")
        out += ordered_partitions([m for lv in levels for m in lv])
    if sweep.get("alternatives"):
        out += [[list(lv) for lv in h] for h in sweep["alternatives"]]
    if not out:
        out = [levels]
    seen, unique = set(), []
    for h in out:
        key = hierarchy_label(h)
        if key not in seen:
            seen.add(key)
            unique.append(h)
    return unique


def _axis(sweep: dict, key: str, default):
    v = sweep.get(key)
    if v is None:
        return [default], False
    v = list(v)
    if not v:
        raise ValueError(f"sweep.{key} is an empty list: give at least one value or remove it")
    return v, True


def expand_trials(levels: list[list[str]], gains: GainsConf | dict | None, sweep: SweepConf | dict | None):
    """Trials of the job. Returns (trials, model_keys, data_keys): each trial's ``model`` and
    ``data`` index into model_keys (stature factor, per-segment factors) and data_keys (seed).
    ``gains`` and ``sweep`` are the job's config groups (dicts: missing keys take the schema's
    defaults)."""
    gains = asdict(gains) if isinstance(gains, GainsConf) else asdict(GainsConf(**(gains or {})))
    sweep = {k: v for k, v in (asdict(sweep) if isinstance(sweep, SweepConf) else dict(sweep or {})).items()
             if v is not None}
    hs = hierarchies(levels, sweep)
    kp, kp_swept = _axis(sweep, "kp", gains["kp"])
    kv_ratio = sweep.get("kv_ratio")
    if kv_ratio is not None and sweep.get("kv") is not None:
        raise ValueError("sweep.kv and sweep.kv_ratio are exclusive: give one of them")
    if kv_ratio is not None:
        kv, kv_swept = _axis(sweep, "kv_ratio", 2.0)
    else:
        kv, kv_swept = _axis(sweep, "kv", gains["kv"])
    pkp, pkp_swept = _axis(sweep, "posture_kp", gains["posture_kp"])
    pkv, pkv_swept = _axis(sweep, "posture_kv", gains["posture_kv"])
    ss, ss_swept = _axis(sweep, "stature_scale", 1.0)
    seg = dict(sweep.get("segment_scale") or {})
    seg_keys = sorted(seg)
    seg_vals = [list(seg[k]) for k in seg_keys]
    seeds, seeds_swept = _axis(sweep, "seeds", None)
    model_keys, data_keys, trials = [], [], []
    for h, a, b, c, d, s, segv, seed in itertools.product(hs, kp, kv, pkp, pkv, ss, itertools.product(*seg_vals), seeds):
        if kv_ratio is not None:
            if np.ndim(a) != 0:
                raise ValueError("sweep.kv_ratio needs scalar kp values")
            b_val = float(b) * float(np.sqrt(a))
        else:
            b_val = b
        mkey = (float(s), tuple(zip(seg_keys, (float(x) for x in segv))))
        if mkey not in model_keys:
            model_keys.append(mkey)
        if seed not in data_keys:
            data_keys.append(seed)
        params = {}
        if len(hs) > 1:
            params["hierarchy"] = hierarchy_label(h)
        if kp_swept:
            params["kp"] = float(a)
        if kv_swept:
            params["kv_ratio" if kv_ratio is not None else "kv"] = float(b)
        if kv_ratio is not None:
            params["kv"] = b_val
        if pkp_swept:
            params["posture_kp"] = float(c)
        if pkv_swept:
            params["posture_kv"] = float(d)
        if ss_swept:
            params["stature_scale"] = float(s)
        for k, x in zip(seg_keys, segv):
            params[f"scale_{k}"] = float(x)
        if seeds_swept:
            params["seed"] = int(seed)
        tasks = TaskSpec(levels=h, kp=a, kv=b_val, posture_kp=float(c), posture_kv=float(d))
        trials.append(Trial(tasks, model=model_keys.index(mkey), data=data_keys.index(seed), params=params))
    return trials, model_keys, data_keys
