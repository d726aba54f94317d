# Noise seeds (one batch, one data item per seed): use with data.noise_mm > 0.
seeds: [0, 1, 2, 3, 4, 5, 6, 7]
