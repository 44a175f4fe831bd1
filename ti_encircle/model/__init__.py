"""The model's pure mathematics beyond the paper's fixed ring (docs/maneuver.md).

:mod:`.target_input` (the target's input u_T(t) of (2), its array encoding and exact response),
:mod:`.target_step` (the forced target's exact step, by which both backends advance it),
:mod:`.rotating_slots` (the rotating offset d(t) of (18), its derivatives and the feed-forward of
(21)) and :mod:`.maneuver_margins` (what the sign gains of (9), (16) and (21) must dominate).
Pure NumPy, no Taichi, no configuration: config/ (the ``validate`` warnings), problem (the arrays),
both backends (the reference evaluates u_T from here) and metrics use them, as they use
:mod:`ti_encircle.theory`.
"""
