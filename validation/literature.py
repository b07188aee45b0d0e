"""The literature and seed checks of ``make validate``: limbsim's figures against published ones
and against the constants printed in the course documents.

Literature checks (:func:`literature_checks`; literature.md sections 3 and 5): the small-swing
period of Winter's shank+foot pendulum for 160 cm / 60 kg (1.188 s computed in literature.md) and
against the typical healthy trace's periods (1.10 s); the simulated ``knee-pendulum`` scenario's
damped period, damping ratio and relaxation index against the same trace and the healthy cut-off
(RI > 1.2; normal ~1.6 per Bajd & Vodovnik 1984, unverified).

Seed constants (:func:`seed_constant_checks`): the arm's K11 ... G3 (BW 70 kg, BH 1.72 m,
g 9.81, table ``course``) and the knee's L, m, I, m L^2/4, D and m g L/2 (g 9.8) as printed in the
course documents, to half a unit of the last printed digit, from the constants that
``limbsim model ... --json`` prints (:func:`limbsim.analysis.matrix_form.to_dict`).

References
----------
- Whelan A et al. (2018). J NeuroEng Rehabil 15:68, doi:10.1186/s12984-018-0411-x (relaxation
  index); typical trace: omicsonline.org 2161-0673-S6-001, Fig 1 (literature.md section 3).
- Winter DA. Biomechanics and Motor Control of Human Movement, Table 4.1 (literature.md 4a).
"""

from __future__ import annotations

import math

from limbsim.model.chain import build_chain
from limbsim.model.subject import Subject
from validation.checks import Check

#: Winter shank+foot small-swing period for 160 cm / 60 kg, s (literature.md 3, computed there
#: from D = 0.306 kg m^2 and m g d = 8.56 N m, so good to about +-0.002 s).
WINTER_PERIOD_160_60_S = 1.188
WINTER_PERIOD_TOL_S = 0.002
#: Periods T1-T3 of the typical healthy pendulum trace, s (literature.md 3: 1.10, 1.10, 1.09 s);
#: the subject is unknown, so a +-10 % band.
TRACE_PERIOD_S = 1.10
TRACE_PERIOD_TOL_S = 0.11
#: Log-decrement damping ratio of the typical trace (literature.md 3: 0.06-0.07).
TRACE_DAMPING_RATIO = 0.065
TRACE_DAMPING_RATIO_TOL = 0.015
#: Relaxation index cut-off: RI over 1.20 is MAS grade 1 in hemiplegia (literature.md 3).
RI_CUTOFF = 1.2
#: Normal RI of Bajd & Vodovnik (1984), unverified (literature.md 3 [U]).
RI_NORMAL = 1.6


def literature_checks() -> list[Check]:
    """The Winter pendulum period and the ``knee-pendulum`` scenario's pendulum metrics."""
    from limbsim.analysis.pendulum import pendulum_metrics, small_angle_period_s
    from limbsim.sim.simulation import run

    winter = build_chain("knee", Subject(60.0, 1.60), "winter", 9.81)
    period = small_angle_period_s(winter)
    res = run("knee-pendulum")
    m = pendulum_metrics(res.t, res["knee_deg"])
    ri = m.relaxation_index if m.relaxation_index is not None else math.nan
    td = m.damped_period_s if m.damped_period_s is not None else math.nan
    zeta = m.damping_ratio if m.damping_ratio is not None else math.nan
    lit = "literature"
    return [
        Check(lit, "knee", "winter", "small-swing period, 160 cm / 60 kg, g 9.81",
              "literature.md 3 (computed)", "T = 2 pi sqrt(D / m g d) (s)", period,
              WINTER_PERIOD_TOL_S, "near", WINTER_PERIOD_160_60_S),
        Check(lit, "knee", "winter", "small-swing period, 160 cm / 60 kg, g 9.81",
              "typical trace T1-T3", "T (s)", period, TRACE_PERIOD_TOL_S, "near", TRACE_PERIOD_S,
              note="trace periods 1.10, 1.10, 1.09 s; this T has gravity only, the trace's knee "
                   "also passive stiffness"),
        Check(lit, "knee", "winter", "knee-pendulum scenario, damped period",
              "typical trace T1-T3", "median period Td (s)", td, TRACE_PERIOD_TOL_S, "near",
              TRACE_PERIOD_S, note="periods " + ", ".join(f"{p:.3f}" for p in m.periods_s)),
        Check(lit, "knee", "winter", "knee-pendulum scenario, damping ratio",
              "typical trace (0.06-0.07)", "log-decrement zeta", zeta, TRACE_DAMPING_RATIO_TOL,
              "near", TRACE_DAMPING_RATIO, note=f"{m.number_of_oscillations} oscillations"),
        Check(lit, "knee", "winter", "knee-pendulum scenario, relaxation index",
              "healthy cut-off (MAS 1 above)", "RI = F1amp / Plat", ri, RI_CUTOFF, "min",
              note=(f"R2n = RI / {RI_NORMAL:g} = {ri / RI_NORMAL:.3f} (normal RI ~{RI_NORMAL:g}, "
                    f"Bajd & Vodovnik 1984, unverified); typical trace RI 1.87")),
    ]


#: The arm constants as printed in the course's "Summary of Constants" (BW 70, BH 1.72, g 9.81).
SEED_ARM_CONSTANTS = {"K11": "0.185", "K22": "0.053", "K33": "0.00136", "K12": "0.072",
                      "K13": "0.006", "K23": "0.0055", "G1": "6.95", "G2": "2.39", "G3": "0.20"}
#: The knee constants as printed in the course's knee matrix form (BW 70, BH 1.72, g 9.8).
SEED_KNEE_CONSTANTS = {"L": "0.437525", "m": "3.22", "I": "0.2054661882",
                       "mL^2/4": "0.1540996411", "D": "0.3595658293", "mgL/2": "6.90326945"}


def _half_unit(printed: str) -> float:
    """Half a unit of the last printed digit."""
    decimals = len(printed.split(".")[1]) if "." in printed else 0
    return 0.5 * 10.0 ** -decimals


def seed_constant_checks() -> list[Check]:
    """The seeds' printed constants against ``limbsim model ... --json``'s ``constants``."""
    from limbsim.analysis.matrix_form import to_dict
    from limbsim.model.chain import build_model

    subject = Subject(70.0, 1.72)
    arm = to_dict(build_model("arm", subject, "course", 9.81))["constants"]
    knee = to_dict(build_model("knee", subject, "course", 9.8))["constants"]
    knee_values = {"L": knee["L"], "m": knee["m"], "I": knee["I"],
                   "mL^2/4": knee["m"] * knee["d"] ** 2, "D": knee["D"], "mgL/2": knee["mgL_2"]}
    rows = []
    for model, printed, values, g in (("arm", SEED_ARM_CONSTANTS, arm, 9.81),
                                      ("knee", SEED_KNEE_CONSTANTS, knee_values, 9.8)):
        for name, text in printed.items():
            rows.append(Check("seed", model, "course", f"constant {name} (BW 70, BH 1.72, g {g:g})",
                              "course documents", name, float(values[name]), _half_unit(text),
                              "near", float(text), reference_text=text))
    return rows
