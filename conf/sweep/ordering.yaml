# Ordering/grouping ablation (one batch): every way to group the configured markers into
# subsets and order the subsets (75 hierarchies for the paper's four markers).
groupings: ordered_partitions
