# @package backend.gap
# No reality gap: the simulated field is the nominal arena (the twin of today, row for row).
# Schema and meaning of every key: sim2real.robots.gap_params.GapParams (docs/guide/reality-gap.md).
name: none
