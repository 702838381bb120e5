"""Exercise 6: one level of the strict-priority cascade (Sec. IV of the paper, after Herzog et
al. 2016): a least-squares task solved in the null space of the levels above, with every
inequality of the levels above kept as a hard bound.

Task: write ``solve_level(level, above, settings)``. The levels above hand on a point x (n,), an
orthonormal basis Z (n x r) of the freedom they left (x + Z z changes none of their equalities)
and their inequality rows, lower_held <= C_held x <= upper_held. Level k has equality rows
A x = b (weights W) and inequality rows lower_k <= C x <= upper_k; over x + Z z and one slack s_j
per own inequality row it solves

    min_{z, s}  (A (x + Z z) - b)^T W (A (x + Z z) - b) + s^T V s + eps ||z||^2
    s.t.  held_lower <= C_held (x + Z z) <= held_upper        (the levels above: hard)
          lower_k    <= C (x + Z z) + s  <= upper_k           (its own: relaxed by s)

Steps (the names are those of controllers/qp/strict_priority.py, which you may import from):
    1. A, b, w, C, lower, upper, slack_weight = level.stacked
    2. H = (A Z)^T diag(w) (A Z) + settings.regularization I,   g = -(A Z)^T diag(w) (b - A x)
    3. G = [C_held Z; C Z], bounds relative to x: [held_lower; lower] - [C_held x; C x] (and
       upper alike); solve with primal_active_set(H, g, slack_weight, G, lower_z, upper_z,
       ones(m_in), decrease_tol=1e-13) from controllers.qp.active_set (a step that lowers the
       cost by less counts as zero): it returns (w_found, y, iterations) or None
       (then return LevelStep(above, zeros(r + m_in), 0, False, 0)). With r = 0 (nothing left to
       move) only the slacks remain: w_found = clip(0, own rows' lower_z, upper_z).
    4. x_below = x + Z w_found[:r]
    5. Consume the equalities: the rows of A Z whose row of A has a nonzero norm
       (np.linalg.norm(A, axis=1)), each divided by that norm; (Z_null, rank) =
       null_space_basis(those rows, settings.rank_tol); Z_below = Z Z_null
    6. Hold every inequality, the level's own included, with what it needed at x_below:
       C_held_below = [C_held; C], bounds [held_lower; lower - settings.hold_tol] and
       [held_upper; upper + settings.hold_tol], widened to contain C_held_below x_below
       (np.minimum / np.maximum with it)
    7. return LevelStep(AboveLevel(x_below, Z_below, C_held_below, lower_b, upper_b), w_found,
       rank, True, iterations)

Arguments: ``level`` a controllers.qp.problem.Level; ``above`` an AboveLevel (x, Z, C_held,
held_lower, held_upper; x in the decision variables' units: joint accelerations in rad/s^2 or
m/s^2 and contact wrenches in N, N m); ``settings`` a CascadeSettings. Returns a LevelStep.

Check by hand: n = 2, nothing above (AboveLevel.start(2)), one equality x_0 + x_1 = 2 and the
inequality x_0 <= 0.5 at the same level, CascadeSettings(): the equality alone would take the
smallest step, x = (1, 1); with the inequality the level's optimum meets both,
x_below = (0.5, 1.5) (no slack), Z_below the single column +-(-1, 1)/sqrt(2), rank 1.

The robot uses it when the textbook cascade solves the HID (the exercise switches it on).
"""


def solve_level(level, above, settings):
    raise NotImplementedError("exercise 6: one level of the cascade in the null space above")
