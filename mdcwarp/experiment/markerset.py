"""The marker-set job: fit a marker set to a static trial and write it as a reusable YAML.

A lab writes its marker set once with each label's segment only (offsets optional), fits it to a
subject's static trial here, and passes the written file as ``model.markerset`` from then on: its
offsets are the priors of every later subject's fit.
"""

from __future__ import annotations

import logging
import os
from datetime import date

from omegaconf import OmegaConf

from ..data.readers import read_markers
from ..fit.scaling import fit_subject, fitted_markerset
from .config import MarkersetConf
from .track import functional_centres_of, model_from_config, without_outliers

__all__ = ["run_markerset"]

log = logging.getLogger("mdcwarp")


def run_markerset(cfg, outdir: str) -> str:
    """Fit ``cfg.model.markerset`` to the static trial ``cfg.data.static`` (else ``cfg.data.path``),
    with the joint centres and knee axes of ``cfg.data.functional`` where given, write the fitted
    set and return its path."""
    cfg = cfg if isinstance(cfg, MarkersetConf) else OmegaConf.to_object(OmegaConf.merge(OmegaConf.structured(MarkersetConf), cfg))
    dc, mc = cfg.data, cfg.model
    path = dc.static or dc.path
    if dc.kind not in ("c3d", "trc") or not path:
        raise ValueError("experiments/markerset.py needs a static trial: data=trc data.path=static.trc (or data=c3d)")
    kw = {"up": dc.up} if dc.up else {}
    generic = model_from_config(mc)
    static = without_outliers(dc, read_markers(str(path), **kw), generic)
    centres = functional_centres_of(dc, generic, static) if dc.functional else None
    model, fit = fit_subject(generic, static, mass=float(mc.mass), fitted_on=f"static trial {path}", centres=centres,
                             feet_flat=dc.feet_flat, standing=dc.standing)
    base = os.path.splitext(os.path.basename(str(mc.markerset)))[0]
    name = cfg.name or f"{base}_fitted"
    out = cfg.out or os.path.join(outdir, f"{name}.yaml")
    os.makedirs(os.path.dirname(os.path.abspath(out)), exist_ok=True)
    header = (f"Marker set {name}: {mc.markerset} fitted by mdcwarp to {path} on {date.today().isoformat()}.\n"
              f"Offsets [m] in the segment frames at the fitted stature {fit.stature:.3f} m (segment factors divided out);\n"
              f"static marker RMS {1e3 * fit.rms_after:.1f} mm over {len(fit.registered)} markers. Pass it as model.markerset=FILE.")
    if fit.centres:
        header += (f"\nJoint centres from the functional trial {dc.functional} (standard error [mm]): "
                   + ", ".join(f"{k} {1e3 * v:.1f}" for k, v in fit.centres.items()))
    if fit.warnings:
        header += "\nPlausibility warnings of the fit:\n" + "\n".join(f"  {w}" for w in fit.warnings)
    tmp = out + ".partial"
    with open(tmp, "w") as f:
        f.write(fitted_markerset(model, name).to_yaml(header))
    os.replace(tmp, out)
    log.info("wrote the fitted marker set %s (%d markers): use model.markerset=%s", out, model.nmarkers, os.path.abspath(out))
    return out
