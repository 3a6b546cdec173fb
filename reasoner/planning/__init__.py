"""Tidy-up planning: task model -> problem.pddl -> Fast Downward (via unified-planning).

Layers by role, as in unified-planning: `problem` (the model the KB fills), `pddl` (writer),
`solve` (engines), `validate` (plan checking), `explain` (why there is no plan).
"""
