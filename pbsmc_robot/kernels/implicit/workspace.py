"""The implicit step's workspace: its fields, in storage order, one purpose each.

The solver branches (quadratic, s = 2, box QP, s = 1 or inf with r > 1, general s) exclude
one another within a step; fields shared by branches have the same purpose in each (the box
QP's bounds are the box QP's bounds whichever branch sets the box).
"""

from __future__ import annotations

from pbsmc_robot.kernels.layout import INDEX, MATRIX, VECTOR, Field, Layout

IMPLICIT = Layout(
    "ImplicitWorkspace",
    __name__,
    [
        Field("eigvec", MATRIX, r"Eigenvectors of :math:`\tilde\Lambda` (warm start of the next step's Jacobi sweep)."),
        Field("metric", MATRIX, r"The metric used: :math:`\tilde\Lambda`, or its positive part."),
        Field("hessian", MATRIX, "Hessian of the inner problem: the box QP's, or Newton's step's (general s)."),
        Field("cholesky", MATRIX, "Cholesky factor of ``hessian`` (its free block for the box QP)."),
        Field("metric_inverse", MATRIX, "The metric's inverse (s = 1 or inf with r > 1, general s)."),
        Field("newton_quadratic", MATRIX, "Quadratic term of Newton's problem (general s)."),
        Field("jacobi_mv", MATRIX, r"Jacobi sweep on :math:`\tilde\Lambda`: the product with V."),
        Field("jacobi_rotated", MATRIX, r"Jacobi sweep on :math:`\tilde\Lambda`: the matrix rotated to diagonal."),
        Field("eig", VECTOR, r"Eigenvalues of :math:`\tilde\Lambda`."),
        Field("eig_used", VECTOR, "The eigenvalues used (floored: the positive part)."),
        Field("start_basis", VECTOR, r":math:`V^\top w`, the start in the metric's eigenbasis."),
        Field("x_basis", VECTOR, "Quadratic, s = 2: the proximal point in the eigenbasis, :math:`V^\\top x`."),
        Field("g_basis", VECTOR, "s = 2: the implicit gradient in the eigenbasis, :math:`V^\\top g`."),
        Field("scaled_start", VECTOR, r"s = 2: :math:`V^\top w / \|w\|_\infty` (the scalar root's data)."),
        Field("l1l2_start_basis", VECTOR, r"L1L2: :math:`V^\top P w`, :math:`P = (I + h'\beta L)^{-1}`."),
        Field("l1l2_eig", VECTOR, r"L1L2: the eigenvalues of :math:`P L`."),
        Field("start", VECTOR, "The box QP's start: w, or L1L2's P w."),
        Field("qp_z", VECTOR, "Box QP variable (warm start)."),
        Field("qp_state", VECTOR, "Box QP active set: -1 lower bound, 0 free, +1 upper bound (warm start)."),
        Field("qp_linear", VECTOR, "Box QP linear term."),
        Field("qp_lower", VECTOR, "Box QP lower bounds."),
        Field("qp_upper", VECTOR, "Box QP upper bounds."),
        Field("qp_rhs", VECTOR, "Box QP: right-hand side, then solution, of the face's Cholesky solve."),
        Field("qp_solution", VECTOR, "Box QP: the minimizer on the current face."),
        Field("inverse_eig", VECTOR, "1 / eig_used (the metric's inverse in its eigenbasis)."),
        Field("inverse_metric_start", VECTOR, r":math:`L^{-1} w` (the x = 0 test and the s = inf root)."),
        Field("metric_g", VECTOR, "s = inf: :math:`L g = (w - x)/h'`."),
        Field("newton_linear", VECTOR, r"General s: Newton's linear term (:math:`L^{-1} w`, or w)."),
        Field("newton_gradient", VECTOR, "General s: the gradient of the power term at the iterate or trial point."),
        Field(
            "power_unit",
            VECTOR,
            r"General s: :math:`\mathrm{sgn}(y)(|y|/\|y\|_p)^{p-1}`, the power term's unit direction.",
        ),
        Field("newton_direction", VECTOR, "General s: Newton's direction."),
        Field("newton_residual", VECTOR, "General s: minus the gradient of Newton's objective."),
        Field("newton_trial", VECTOR, "General s: Newton's trial point (line search)."),
        Field("free_index", INDEX, "Box QP and Newton: indices of the free variables (a float row viewed as int64)."),
    ],
)
"""The implicit step's fields, in storage order."""
ImplicitWorkspace = IMPLICIT.type
