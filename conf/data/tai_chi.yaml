# Embedded default: synthetic tai chi ("cloud hands") with a known joint trajectory. Keys and their
# defaults: DataConf in mdcwarp/experiment/config.py.
#   duration [s], rate [Hz], period [s] (one cloud-hands cycle), noise_mm (marker noise, standard
#   deviation per coordinate [mm]), gaps (number of gaps cut into random markers), gap_length [s],
#   seed, gen_scale (stature factor of the generating model against the reconstruction model)
kind: tai_chi
