"""The admittance paper's controller gains (Tables 1-4) as data, and the default rule.

Every gain of the seven admittance laws is a diagonal matrix; a :class:`GainCell` holds
its diagonal entry with the table, column and row it was read from. The paper writes
``diag{val}`` for "val on every diagonal entry" (n entries in joint space, m in task
space, Section 4), so one number per cell.

How the cells were read (the tables' extracted text leaves some cells empty):

- **Shared rows.** Λ is printed once, in the "Adaptive PD" (Tables 1-2) or "PID" (Tables
  3-4) column, with the "Sliding PD" cell empty in all four tables; the sliding laws (33),
  (53) need Λ in Ω (24), (53), so the cell is read as spanning both columns: Λ = 90 for
  the sliding laws too. K_s is likewise printed once in Tables 1 and 3 (0.9) and read as
  spanning both columns; Tables 2 and 4 give both (3 and 2).
- **"K_i, k_1, k_2".** Tables 3-4 share one row for the PID's integral gain K_i (51) and
  the super-twisting gains k_1, k_2 (53). Table 4 gives two cells: K_i = 1.5 (PID) and
  k_1 = k_2 = 0.5 (Sliding PD). Table 3 gives one (0.15, in the PID column) with the
  Sliding PD cell empty; read as spanning both columns: K_i = k_1 = k_2 = 0.15.
- **K_Θ.** Table 1 prints ``1 × 10⁻³`` without ``diag``, Table 2 ``diag{0.1}``; both are
  read as K_Θ = value · I_p (p = 4 per moving body, :mod:`symosc.symbolic.regressor`).
  The update (29) divides by K_Θ, so these are fast adaptations (K_Θ⁻¹ = 1e3 and 10 per
  parameter); had the experiments multiplied by the printed value, their update gains
  were 1e-3 and 0.1. The paper does not say which; the value is kept as printed.
- **"Classical PD".** The column's K_p, K_v are used by ``adm_pd`` (6) as torque-level
  gains (N·m/rad, N·m·s/rad) and by ``adm_model`` (16) as the acceleration-level gains of
  u_i (1/s², 1/s); in task space (Tables 3-4) by ``adm_task_model`` (50) (1/s², 1/s).
  Table 1 gives K_p = 50 × 10² = 5e3, Table 3 K_p = 50 × 10³ = 5e4, as printed.

Default rule for other robots (``orient5``, ``orient6`` or any robot with an
``[admittance]`` table): the exoskeleton's Tables 2 (joint space) and 4 (task space),
the paper's gains for its larger robot, on every joint or task row. The paper tuned its
gains by hand on its hardware (Section 4); they are a starting point, not a guarantee:
``symosc verify`` checks Theorems 1-3 for a robot's gains.
"""

from __future__ import annotations

from dataclasses import dataclass


@dataclass(frozen=True)
class GainCell:
    """One diagonal gain read from the paper.

    Attributes:
        value: the diagonal entry.
        table: the paper's table (1-4).
        column: the table's column ("Classical PD", "Adaptive PD", "PID", "Sliding PD").
        row: the table's row label as printed ("K_p", "Λ", "K_i, k_1, k_2", ...).
        note: how an ambiguous cell was read (empty when the cell is printed as used).
    """

    value: float
    table: int
    column: str
    row: str
    note: str = ""

    @property
    def source(self) -> str:
        """"the admittance paper, Table N, column C, row R" (and the reading, if any)."""
        text = f"the admittance paper, Table {self.table}, column '{self.column}', row '{self.row}'"
        return f"{text} ({self.note})" if self.note else text


_SPAN = "cell printed once, read as spanning the PID/Adaptive and Sliding columns"


def _joint(table: int, kp: float, kv: float, lam: float, km: float, k_theta: float, ks_adaptive: float,
           ks_sliding: float, ks_note: str = "") -> dict:
    classical = "Classical PD"
    return {
        "adm_pd": {"Kp": GainCell(kp, table, classical, "K_p"), "Kv": GainCell(kv, table, classical, "K_v")},
        "adm_model": {"Kp": GainCell(kp, table, classical, "K_p", "used as u_i's acceleration gain, eq. (16)"),
                      "Kv": GainCell(kv, table, classical, "K_v", "used as u_i's acceleration gain, eq. (16)")},
        "adm_adaptive": {"Lambda": GainCell(lam, table, "Adaptive PD", "Λ"),
                         "Ks": GainCell(ks_adaptive, table, "Adaptive PD", "K_s"),
                         "K_theta": GainCell(k_theta, table, "Adaptive PD", "K_Θ")},
        "adm_sliding": {"Lambda": GainCell(lam, table, "Sliding PD", "Λ", _SPAN),
                        "Ks": GainCell(ks_sliding, table, "Sliding PD", "K_s", ks_note),
                        "Km": GainCell(km, table, "Sliding PD", "K_m")},
    }


def _task(table: int, kp: float, kv: float, lam: float, ki: float, k12: float, ks_pid: float, ks_sliding: float,
          k12_note: str = "", ks_note: str = "") -> dict:
    classical, row = "Classical PD", "K_i, k_1, k_2"
    return {
        "adm_task_model": {"Kp": GainCell(kp, table, classical, "K_p"), "Kv": GainCell(kv, table, classical, "K_v")},
        "adm_task_pid": {"Lambda": GainCell(lam, table, "PID", "Λ"), "Ks": GainCell(ks_pid, table, "PID", "K_s"),
                         "Ki": GainCell(ki, table, "PID", row)},
        "adm_twisting": {"Lambda": GainCell(lam, table, "Sliding PD", "Λ", _SPAN),
                         "Ks": GainCell(ks_sliding, table, "Sliding PD", "K_s", ks_note),
                         "k1": GainCell(k12, table, "Sliding PD", row, k12_note),
                         "k2": GainCell(k12, table, "Sliding PD", row, k12_note)},
    }


#: robot name → law → tau input name → the cell (Tables 1-4 of the admittance paper).
TABLES: dict[str, dict[str, dict[str, GainCell]]] = {
    # Table 1 (2-DOF, joint space) and Table 3 (2-DOF, task space).
    "pantilt": {**_joint(1, kp=50e2, kv=100.0, lam=90.0, km=0.15, k_theta=1e-3, ks_adaptive=0.9, ks_sliding=0.9,
                         ks_note=_SPAN),
                **_task(3, kp=50e3, kv=100.0, lam=90.0, ki=0.15, k12=0.15, ks_pid=0.9, ks_sliding=0.9,
                        k12_note=_SPAN, ks_note=_SPAN)},
    # Table 2 (4-DOF, joint space) and Table 4 (4-DOF, task space).
    "exo4": {**_joint(2, kp=4e3, kv=10.0, lam=90.0, km=1.0, k_theta=0.1, ks_adaptive=3.0, ks_sliding=2.0),
             **_task(4, kp=4e3, kv=10.0, lam=90.0, ki=1.5, k12=0.5, ks_pid=3.0, ks_sliding=2.0)},
}
#: The robot whose tables are the default of every other robot.
DEFAULT_TABLES = "exo4"
#: The seven admittance laws.
LAWS = ("adm_pd", "adm_model", "adm_adaptive", "adm_sliding", "adm_task_model", "adm_task_pid", "adm_twisting")


def paper_gains(robot_name: str, law: str) -> dict[str, GainCell]:
    """The gains of ``law`` for ``robot_name``: its table, or the default rule's (exo4's).

    Raises:
        KeyError: ``law`` is not one of :data:`LAWS`.
    """
    return TABLES.get(robot_name, TABLES[DEFAULT_TABLES])[law]


def gains_config(robot_name: str, law: str) -> dict:
    """The gains' entry of a controller's ``config``: value and source per input."""
    return {name: {"value": cell.value, "source": cell.source} for name, cell in paper_gains(robot_name, law).items()}
