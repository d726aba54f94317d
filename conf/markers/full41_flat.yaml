# All 41 CMU markers at one priority level (a weighted least-squares task in the hierarchy's
# terms): no marker group can override another. On fast, large motion (CMU 85_02) where the
# model cannot place every marker at once, this keeps the reconstruction whole; the strict
# 7-level hierarchy (full41) lets the distal levels lose their directions and diverges there.
levels:
  - [LFWT, RFWT, LBWT, RBWT, C7, T10, CLAV, STRN, RBAC,
     LSHO, RSHO, LFHD, RFHD, LBHD, RBHD,
     LUPA, LELB, RUPA, RELB,
     LFRM, LWRA, LWRB, RFRM, RWRA, RWRB, LFIN, RFIN,
     LTHI, LKNE, RTHI, RKNE,
     LSHN, LANK, RSHN, RANK,
     LHEE, LTOE, LMT5, RHEE, RTOE, RMT5]
