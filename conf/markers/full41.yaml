# All 41 CMU markers in 7 levels, trunk first, then limbs proximal to distal.
levels:
  - [LFWT, RFWT, LBWT, RBWT, C7, T10, CLAV, STRN, RBAC]
  - [LSHO, RSHO, LFHD, RFHD, LBHD, RBHD]
  - [LUPA, LELB, RUPA, RELB]
  - [LFRM, LWRA, LWRB, RFRM, RWRA, RWRB, LFIN, RFIN]
  - [LTHI, LKNE, RTHI, RKNE]
  - [LSHN, LANK, RSHN, RANK]
  - [LHEE, LTOE, LMT5, RHEE, RTOE, RMT5]
