"""The numbers printed in Shekhawat & Sinha's paper, verbatim, for comparison.

Nothing here is computed: these are the paper's own values (its Table 2, the equilibria of
its Fig. 5, the throttles quoted in its text), so that every figure and table of the report
can show them beside ours.
"""

from __future__ import annotations

__all__ = ["TABLE2", "FIG5", "TEXT", "ETA_FIG9", "ETA_FIG10_PAPER", "STEP_TIME_FIG9"]

#: Table 2 of the paper: ``(eta, k, (lambda_1, lambda_2, lambda_3))`` in its column order.
TABLE2 = (
    (0.487, 0.865, (-0.03709, -0.8645 + 0.5025j, -0.8645 - 0.5025j)),
    (0.500, 0.877, (-0.03757, -0.9123 + 0.4092j, -0.9123 - 0.4092j)),
    (0.518, 0.892, (-0.03825, -0.9910 + 0.1333j, -0.9910 - 0.1333j)),
    (0.524, 0.898, (-0.03848, -0.8130, -1.229)),
    (0.554, 0.923, (-0.03957, -0.5325, -1.8771)),
    (0.649, 0.999, (-0.02910, -0.0428, -30.435)),
)

#: Fig. 5: ``(k, R [m], phi [rad], type)`` with ``a = omega = 1``.
FIG5 = (
    (0.5, 0.866, 0.523, "stable focus"),
    (0.95, 0.312, 1.253, "stable node"),
)

#: Values quoted in the paper's text (as printed).
TEXT = {
    "k_focus_node": "2/sqrt(5) = 0.894",
    "eta_engage": "0.65",
    "eta_focus_node": "~0.52",
}

#: The throttle steps of Figs. 9 and 10. The paper says "slightly beyond the minimum value
#: (eta = 0.65)" for Fig. 9 (we take 0.66) and "eta = 0.65" for Fig. 10.
ETA_FIG9 = 0.66
STEP_TIME_FIG9 = 10.0
ETA_FIG10_PAPER = 0.65
