# Every marker of the marker set that the data contain, at one priority level ("*" expands to them).
levels:
  - ["*"]
