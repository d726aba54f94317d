# Every priority order of the configured subsets (markers.levels), grouping kept.
orderings: permutations
