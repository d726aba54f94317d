# Default human (de Leva 1996), scaled by stature [m] and body mass [kg].
stature: 1.741
mass: 73.0
sex: male            # male | female (de Leva column)
root: floating       # floating (6 pelvis coordinates, residual forces) | fixed
markerset: cmu41     # bundled marker set name or path to a marker-set YAML
segment_scale: {}    # per-segment length factors, e.g. {upper_arm: 1.05, thigh_l: 0.98}
