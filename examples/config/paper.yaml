# The paper's behaviour (docs/tuning.md "Paper mode"): eq. 10's corridor with the paper's
# evidence rule, the paper's speck filter (every segment below min_segment_size goes, at every
# depth), the paper's sky rule (eq. 6-8, texture along rows), and the stereo matcher's
# output as it is (no texture check). Goal distance, near-field memory and the turn toward a
# goal behind only act in the safe model, so they are off here too.
corridor:
  model: paper
stages:
  speck:
    rule: paper
  sky:
    rule: paper
matcher:
  min_texture: 0
