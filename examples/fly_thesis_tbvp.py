"""Fly the thesis TBVP scenario from Python and plot it (thesis figs. 7.x style).

    PYTHONPATH=build/python python3 examples/fly_thesis_tbvp.py [out.png]
"""
import pathlib
import sys

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

import quadgnc  # noqa: E402

root = pathlib.Path(__file__).resolve().parents[1]
out_png = pathlib.Path(sys.argv[1] if len(sys.argv) > 1 else root / "out" / "thesis-tbvp.png")

r = quadgnc.run(root / "scenarios" / "thesis-tbvp.toml")
s = r["summary"]
print(f"{s['scenario']} ({s['method']}): {s['steps']} samples, "
      f"final error {s['final_position_error_m']:.4f} m, peak tilt {s['max_tilt_deg']:.2f} deg, "
      f"median solve {s['solve_time_us']['median']:.0f} us")

t = r["t_s"]
fig, axes = plt.subplots(2, 2, figsize=(12, 8), constrained_layout=True)
for i, name in enumerate("xyz"):
    axes[0, 0].plot(t, r["position_m"][:, i], label=f"{name}")
    axes[0, 0].plot(t, r["reference_m"][:, i], "--", color="gray", lw=0.8)
axes[0, 0].set(title="Position (dashed: reference)", xlabel="t [s]", ylabel="m")
axes[0, 0].legend()
for i, name in enumerate("xyz"):
    axes[0, 1].plot(t, r["velocity_mps"][:, i], label=name)
axes[0, 1].set(title="Velocity", xlabel="t [s]", ylabel="m/s")
axes[0, 1].legend()
axes[1, 0].plot(t, r["rotor_force_n"])
axes[1, 0].axhline(9.0, color="r", ls="--", lw=0.8)
axes[1, 0].axhline(0.1, color="r", ls="--", lw=0.8)
axes[1, 0].set(title="Rotor forces (dashed: limits)", xlabel="t [s]", ylabel="N")
axes[1, 1].semilogy(t, np.maximum(r["solve_time_us"], 1.0))
axes[1, 1].axhline(1e5, color="r", ls="--", lw=0.8)
axes[1, 1].set(title="Solve time per step (dashed: Ts)", xlabel="t [s]", ylabel="us")
out_png.parent.mkdir(parents=True, exist_ok=True)
fig.savefig(out_png, dpi=80)
print(f"wrote {out_png}")
assert s["final_position_error_m"] < 0.05, "the TBVP flight should arrive within 5 cm"
