# The labels of BMClab's Gait.c3d (Motion Analysis, 100 Hz) with the segment each is on, and no
# offsets: the subject fit places them (data.scale=true). Placements as the labels name them:
# SHO acromion, OFF a scapula offset marker, ELB lateral epicondyle, WRI wrist; ASI anterior
# iliac spines, VSAC sacrum; THI, SHA thigh and shank markers; KNE lateral knee, ANK lateral
# malleolus; HEE heel, TOE and FOO forefoot; C7, IJ (jugular notch), PX (xiphoid) on the thorax.
name: bmc_gait
reference_stature: 1.741
markers:
  RSHO: clavicle_r
  ROFF: torso
  RELB: upper_arm_r
  RWRI: forearm_r
  LSHO: clavicle_l
  LELB: upper_arm_l
  LWRI: forearm_l
  RASI: pelvis
  LASI: pelvis
  VSAC: pelvis
  RTHI: thigh_r
  RKNE: thigh_r
  RSHA: shank_r
  RANK: shank_r
  RHEE: foot_r
  RTOE: foot_r
  RFOO: foot_r
  LTHI: thigh_l
  LKNE: thigh_l
  LSHA: shank_l
  LANK: shank_l
  LHEE: foot_l
  LTOE: foot_l
  LFOO: foot_l
  C7: torso
  IJ: torso
  PX: torso
