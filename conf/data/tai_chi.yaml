# Embedded default: synthetic tai chi ("cloud hands") with known joint trajectory.
kind: tai_chi
duration: 20.0     # [s]
rate: 60.0         # [Hz]
period: 8.0        # [s] one cloud-hands cycle
noise_mm: 0.0      # marker noise, standard deviation per coordinate [mm]
gaps: 0            # number of gaps cut into random markers
gap_length: 0.3    # [s]
seed: 0
gen_scale: 1.0     # generating model stature factor vs the reconstruction model (model mismatch)
