# Demircan et al.: {right shoulder, left wrist} at level 1, {left elbow, right wrist} at level 2.
levels:
  - [RSHO, LWRA]
  - [LELB, RWRA]
