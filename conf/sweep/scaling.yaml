# Model scaling sweep (one batch): the data come from the default-size model, the reconstruction
# model is scaled globally (stature factor) and the forearms separately.
stature_scale: [0.90, 0.95, 1.00, 1.05, 1.10]
segment_scale:
  forearm: [0.90, 1.00, 1.10]
