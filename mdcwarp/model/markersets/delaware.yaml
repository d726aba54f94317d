# OpenSim 'Delaware' marker set (Hamner et al. 2010 running data; Gait2354-style labels).
# Placements on the default model [m] for the reference male (stature 1.741 m), segment frames at q = 0
# (x forward, y left, z up). Clusters (thigh/shank triads) and the biceps markers are placed by
# guess (offset_sd 50 mm); the subject fit registers every offset on the static trial.
name: delaware
reference_stature: 1.741
markers:
  R.ASIS: {segment: pelvis, offset: [0.090, -0.120, 0.090]}
  R.Thigh.Upper: {segment: thigh_r, offset: [0.020, -0.100, -0.120], offset_sd: 0.05}
  R.Thigh.Front: {segment: thigh_r, offset: [0.080, -0.050, -0.220], offset_sd: 0.05}
  R.Thigh.Rear: {segment: thigh_r, offset: [-0.040, -0.090, -0.250], offset_sd: 0.05}
  R.Knee.Lat: {segment: thigh_r, offset: [0.000, -0.050, -0.422]}
  R.Knee.Med: {segment: thigh_r, offset: [0.000, 0.050, -0.422]}
  R.Shank.Upper: {segment: shank_r, offset: [0.020, -0.070, -0.120], offset_sd: 0.05}
  R.Shank.Front: {segment: shank_r, offset: [0.070, -0.040, -0.220], offset_sd: 0.05}
  R.Shank.Rear: {segment: shank_r, offset: [-0.030, -0.070, -0.250], offset_sd: 0.05}
  R.Ankle.Lat: {segment: shank_r, offset: [0.000, -0.035, -0.440]}
  R.Ankle.Med: {segment: shank_r, offset: [0.000, 0.035, -0.440]}
  R.Heel: {segment: foot_r, offset: [-0.075, -0.000, -0.050]}
  R.Midfoot.Sup: {segment: foot_r, offset: [0.060, -0.000, -0.020]}
  R.Midfoot.Lat: {segment: foot_r, offset: [0.060, -0.045, -0.060]}
  R.Toe.Tip: {segment: foot_r, offset: [0.190, -0.000, -0.080]}
  R.Toe.Lat: {segment: foot_r, offset: [0.140, -0.045, -0.080]}
  R.Toe.Med: {segment: foot_r, offset: [0.140, 0.030, -0.080]}
  R.Acromium: {segment: clavicle_r, offset: [-0.0435, -0.1489, 0.0178]}  # acromion: on the clavicle
  R.Bicep: {segment: upper_arm_r, offset: [0.040, -0.020, -0.140], offset_sd: 0.05}
  R.Elbow: {segment: upper_arm_r, offset: [0.000, -0.035, -0.282]}
  R.Wrist.Med: {segment: forearm_r, offset: [0.000, 0.025, -0.269]}
  R.Wrist.Lat: {segment: forearm_r, offset: [0.000, -0.035, -0.269]}
  R.Temple: {segment: head, offset: [0.070, -0.065, 0.160]}
  L.ASIS: {segment: pelvis, offset: [0.090, 0.120, 0.090]}
  L.Thigh.Upper: {segment: thigh_l, offset: [0.020, 0.100, -0.120], offset_sd: 0.05}
  L.Thigh.Front: {segment: thigh_l, offset: [0.080, 0.050, -0.220], offset_sd: 0.05}
  L.Thigh.Rear: {segment: thigh_l, offset: [-0.040, 0.090, -0.250], offset_sd: 0.05}
  L.Knee.Lat: {segment: thigh_l, offset: [0.000, 0.050, -0.422]}
  L.Knee.Med: {segment: thigh_l, offset: [0.000, -0.050, -0.422]}
  L.Shank.Upper: {segment: shank_l, offset: [0.020, 0.070, -0.120], offset_sd: 0.05}
  L.Shank.Front: {segment: shank_l, offset: [0.070, 0.040, -0.220], offset_sd: 0.05}
  L.Shank.Rear: {segment: shank_l, offset: [-0.030, 0.070, -0.250], offset_sd: 0.05}
  L.Ankle.Lat: {segment: shank_l, offset: [0.000, 0.035, -0.440]}
  L.Ankle.Med: {segment: shank_l, offset: [0.000, -0.035, -0.440]}
  L.Heel: {segment: foot_l, offset: [-0.075, 0.000, -0.050]}
  L.Midfoot.Sup: {segment: foot_l, offset: [0.060, 0.000, -0.020]}
  L.Midfoot.Lat: {segment: foot_l, offset: [0.060, 0.045, -0.060]}
  L.Toe.Tip: {segment: foot_l, offset: [0.190, 0.000, -0.080]}
  L.Toe.Lat: {segment: foot_l, offset: [0.140, 0.045, -0.080]}
  L.Toe.Med: {segment: foot_l, offset: [0.140, -0.030, -0.080]}
  L.Acromium: {segment: clavicle_l, offset: [-0.0435, 0.1489, 0.0178]}  # acromion: on the clavicle
  L.Bicep: {segment: upper_arm_l, offset: [0.040, 0.020, -0.140], offset_sd: 0.05}
  L.Elbow: {segment: upper_arm_l, offset: [0.000, 0.035, -0.282]}
  L.Wrist.Med: {segment: forearm_l, offset: [0.000, -0.025, -0.269]}
  L.Wrist.Lat: {segment: forearm_l, offset: [0.000, 0.035, -0.269]}
  L.Temple: {segment: head, offset: [0.070, 0.065, 0.160]}
  V.Sacral: {segment: pelvis, offset: [-0.110, 0.000, 0.100]}
  Sternum: {segment: torso, offset: [0.100, 0.000, 0.250]}
  Top.Head: {segment: head, offset: [0.000, 0.000, 0.240]}
