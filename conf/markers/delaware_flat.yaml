# The 40 running markers of the Delaware set at one priority level (L.Bicep is empty in
# subject02_running.trc). On Hamner's running trial this beats the 7-level hierarchy of
# delaware.yaml (9.4 vs 18 mm RMS): there the strict priorities leave the feet only the
# directions the pelvis, trunk, thigh and shank levels did not take.
levels:
  - [R.ASIS, L.ASIS, V.Sacral, Sternum, R.Acromium, L.Acromium, R.Temple, L.Temple, Top.Head,
     R.Thigh.Upper, R.Thigh.Front, R.Thigh.Rear, L.Thigh.Upper, L.Thigh.Front, L.Thigh.Rear,
     R.Shank.Upper, R.Shank.Front, R.Shank.Rear, L.Shank.Upper, L.Shank.Front, L.Shank.Rear,
     R.Heel, R.Midfoot.Sup, R.Midfoot.Lat, R.Toe.Tip, R.Toe.Lat, R.Toe.Med,
     L.Heel, L.Midfoot.Sup, L.Midfoot.Lat, L.Toe.Tip, L.Toe.Lat, L.Toe.Med,
     R.Bicep, R.Elbow, R.Wrist.Med, R.Wrist.Lat, L.Elbow, L.Wrist.Med, L.Wrist.Lat]
