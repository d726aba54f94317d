# The running markers of the Delaware set (41 labels; L.Bicep is empty in subject02_running.trc, so 40)
# in 7 levels: pelvis, trunk, head, thighs, shanks, feet, arms.
levels:
  - [R.ASIS, L.ASIS, V.Sacral]
  - [Sternum, R.Acromium, L.Acromium]
  - [R.Temple, L.Temple, Top.Head]
  - [R.Thigh.Upper, R.Thigh.Front, R.Thigh.Rear, L.Thigh.Upper, L.Thigh.Front, L.Thigh.Rear]
  - [R.Shank.Upper, R.Shank.Front, R.Shank.Rear, L.Shank.Upper, L.Shank.Front, L.Shank.Rear]
  - [R.Heel, R.Midfoot.Sup, R.Midfoot.Lat, R.Toe.Tip, R.Toe.Lat, R.Toe.Med, L.Heel, L.Midfoot.Sup, L.Midfoot.Lat, L.Toe.Tip, L.Toe.Lat, L.Toe.Med]
  - [R.Bicep, R.Elbow, R.Wrist.Med, R.Wrist.Lat, L.Elbow, L.Wrist.Med, L.Wrist.Lat]  # L.Bicep: all zeros in subject02_running
