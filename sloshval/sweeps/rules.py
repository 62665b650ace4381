"""The rules a sweep judges its points by and chooses its --tol timestep by: when a Poincare
section is periodic, what is a jump, how the timestep search goes. Every chain's key holds the
period and --tol rules (a chain file made under other rules is computed again) and the summary
states them."""

__all__ = ["PERIOD_TOL", "PERIOD_FLOOR", "PERIOD_DISTINCT", "PERIOD_MAX", "JUMP_FACTOR", "JUMP_WINDOW",
           "JUMP_MIN_RATIO", "TOL_TRIES", "TOL_SAFETY", "TOL_GROW_MARGIN"]

#: A point's Poincare section (x1 once per forcing period) repeats every k periods when every
#: pair k periods apart differs by at most PERIOD_TOL times the response's own scale, its x1_max
#: over the measured window (not the section's values: the section may sit near a zero crossing
#: of x1). Relative, because what is left of a transient after the settle periods is a fraction
#: of the change of the steady orbit from the previous point, which scales with the response:
#: measured on the shipped demo (damped, delta1 = delta2 = 0.01, 150 settle periods), the
#: period-1 low branch repeats to 3e-4 .. 2e-3 of its x1_max, while the period-2 and
#: non-periodic motions differ by 3e-2 .. 0.5 of it between neighbouring periods. The former
#: absolute 2e-3 in x1 was 2.5 % of the motion at x1_max = 0.08 and let a decaying transient
#: pass as period 3 (omega = 2.42). Below PERIOD_FLOOR (wall angles) the scale is the floor:
#: a response that small is roundoff around rest.
PERIOD_TOL = 2e-3
PERIOD_FLOOR = 1e-9
#: A period k > 1 also needs the k section points to be distinct: every pair j < k periods apart
#: differs by more than PERIOD_DISTINCT times the tolerance. A section that nearly repeats every
#: period but not within the tolerance is a period-1 orbit with a transient left (beating with a
#: free mode near a fraction of the forcing frequency makes every 3rd point close), reported as
#: not periodic, not as period k.
PERIOD_DISTINCT = 10.0
PERIOD_MAX = 8
#: A jump is a step of log x1_max larger than JUMP_FACTOR times the local trend (the median
#: |step| of the JUMP_WINDOW neighbouring steps on either side) and a change by more than the
#: factor JUMP_MIN_RATIO: a resonance curve's own slope between neighbouring grid values stays
#: within a few times that of its neighbours, while a jump to another branch does not. A jump is
#: also the largest step among those neighbours: the steep flank right after a jump is not a
#: second jump (two jumps closer than JUMP_WINDOW grid steps are reported as one).
JUMP_FACTOR = 4.0
JUMP_WINDOW = 3
JUMP_MIN_RATIO = 1.25

#: --tol: a chain's first point runs at a candidate timestep h and at 2h (step doubling, in one
#: batch); the error of x1_max at h is estimated as |x1_max(h) - x1_max(2h)| / (2^p - 1), p the
#: rig's order (ERROR_ORDER: RK4 on the tree rig, 2 on the parallelogram's soft connect). Above
#: tol, h shrinks by TOL_SAFETY (tol / estimate)^(1/p) (by 4 when a run diverged); below
#: tol / (TOL_GROW_MARGIN 2^p), where twice h should still meet tol with a margin of
#: TOL_GROW_MARGIN, h doubles (up to half the sampling interval: samples fall on steps of h and
#: 2h), and a doubled h that misses tol falls back to the last one that met it. At most TOL_TRIES
#: pairs; the accepted run is the chain's first point and its h every later point's.
TOL_TRIES = 6
TOL_SAFETY = 0.8
TOL_GROW_MARGIN = 2.0
