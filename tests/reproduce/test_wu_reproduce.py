"""Wu, Ott, Dietrich's experiments (python -m symosc.reproduce wu), quick path, PDMT only:
Experiment #1 for 2 s, Experiment #2's schedule × 0.25 (9 s), the decoupling check for 2 s.
The properties come from the physics of the runs, not from stored results."""

from __future__ import annotations

import json

import numpy as np

from symosc.reproduce import wu_scenarios as sc
from symosc.reproduce.wu import EXP2_GAINS, hierarchy_robot, reproduce
from symosc.reproduce.wu_report import ROWS, TABLE_II, TABLE_III, winner


def test_wu_quick_pdmt(tmp_path):
    doc, report = reproduce(tmp_path, quick=True, laws=("pdmt",), mass_errors=())
    e1 = doc["experiment1"]["nominal"]["pdmt"][0]
    # Exact model, no external torque, references starting at the start pose at rest: Wu eq. (15)
    # keeps x̃ = 0, so the error is the 1 kHz zero-order hold's (O(Δt · ẍ_des) per step). A bound
    # of 1 mm / 1 mrad is 1/5-1/10 of the paper's best RMS on a real robot (Table II) and far
    # above a correct loop's (measured ~3e-5); a wrong sign, gain or coupling term gives cm.
    assert not e1["diverged"] and set(e1["rms"]) == set(ROWS)
    assert all(np.isfinite(v) and v < 1e-3 for v in e1["rms"].values()), e1["rms"]
    assert e1["sigma_min_J"] > 1e-3  # the path stays away from singular J (q_rest: 0.0116)

    e2 = doc["experiment2"]
    for variant in ("observer", "ground truth"):
        row = e2[variant]["pdmt"]
        assert not row["diverged"], (variant, row["reason"])
        # The observer (K_O = 25 1/s, exact model) estimates the torque on the left shoulder roll
        # after its ramp and 7.5 time constants: within 1 % (first-order filter residue e^-7.5 plus
        # the discrete observer's O(Δt) error while the arm moves).
        tau = sc.SHOULDER_TORQUE
        assert abs(row["left_roll_applied_Nm"] - tau) < 1e-9
        assert abs(row["left_roll_estimated_Nm"] - tau) < 0.01 * tau, row["left_roll_estimated_Nm"]
    # Impedance of L4 (joint level, no reference motion) with ground truth: eq. (15) per level,
    # Λ_4 ẍ̃ + (μ̄ + D_4) ẋ̃ + K_4 x̃ = F_ext,4 = τ (J⁻ᵀ of a joint torque on an L4 joint is that
    # torque on its row). D_4 = 20 dominates, so x̃ settles with time constant ≈ D_4/K_4 = 0.2 s;
    # 0.95 s after the ramp the residue is e^-4.75 ≈ 0.9 %: x̃ = K_4⁻¹ τ within 3 %.
    expected = sc.SHOULDER_TORQUE / EXP2_GAINS["K4"][0]
    deviation = e2["ground truth"]["pdmt"]["left_roll_deviation_rad"]
    assert abs(deviation - expected) < 0.03 * expected, (deviation, expected)
    # Eq. (15) with ground truth: a torque on L4 changes L1 by far less than it changes L4.
    dec = doc["decoupling"]["pdmt"]
    assert not dec["diverged"] and dec["L4_peak_rad"] > 0.05
    assert dec["L1_peak_pos_m"] < 1e-3 * dec["L4_peak_rad"] and dec["L1_peak_ang_rad"] < 1e-3 * dec["L4_peak_rad"]

    # Report: JSON written atomically (no temporary left) and equal to the document; claims whose
    # laws were not run say so.
    assert json.loads((tmp_path / "wu.json").read_text())["experiment1"] == json.loads(json.dumps(doc["experiment1"]))
    assert not [p for p in tmp_path.iterdir() if p.name.startswith(".")]
    assert {p.name for p in tmp_path.glob("*.png")} >= {"wu_exp1_nominal.png", "wu_exp2_fig6_observer.png"}
    verdicts = [c["holds"] for c in doc["claims"]]
    assert len(verdicts) == 5 and verdicts[:4] == [None] * 4 and verdicts[4] is not None
    assert "Table II" in report.read_text()


def test_reference_profiles_and_interaction_forces():
    robot = hierarchy_robot()
    # Experiment #1's tabulated references: ẋ_d = J q̇_d is the central difference of x_d (1e-6 at
    # 1 ms steps for m-scale, s-scale signals: O(Δt²) truncation), starting at rest.
    refs = sc.tabulate(robot, sc.experiment1_path(), 1.0, 1e-3)
    x, v = refs.inputs["x2_d"], refs.inputs["v2_d"][:, :3]
    assert np.max(np.abs((x[2:] - x[:-2]) / 2e-3 - v[1:-1])) < 1e-5
    assert np.allclose(refs.inputs["v1_d"][0], 0.0) and np.allclose(refs.inputs["a4_d"][0], 0.0)
    # The block pushes back along −x only when penetrated: F = −k δ at rest (δ̇ = 0).
    interaction = sc.Interaction(joint_torques=(), wall_x=0.0)
    torque = sc.InteractionTorque(robot, interaction)
    q = np.asarray(robot.q_rest, float)
    force, J = torque.contact_force(q, np.zeros(robot.nv))
    depth = refs.targets[0]["p"][0, 0]  # the left TCP's x at q_rest (wall at x = 0)
    assert np.allclose(force, [-interaction.stiffness * max(depth, 0.0), 0.0, 0.0])
    assert np.allclose(torque(0.0, q, np.zeros(robot.nv)), J.T @ force)
    # Table I gains of Experiments #2 and the paper's 5 % rule on its own tables.
    assert EXP2_GAINS["K1"] == [200.0] * 3 + [50.0] * 3 and EXP2_GAINS["D4"] == [20.0, 20.0]
    laws = ("hpdplus", "hpdplus_eff", "pdmt", "osf")
    assert winner(dict(zip(laws, TABLE_II["L1 pos"]))) == "hpdplus"
    assert winner(dict(zip(laws, TABLE_II["L4"]))) == "osf"  # 0.0200 ≤ 0.95 × 0.0215
    assert winner(dict(zip(laws, TABLE_III["L1 ang"]))) is None  # 0.0126 vs 0.0127
