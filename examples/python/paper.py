"""The paper's experiment from Python (K. Yovchev, "Constrained Output
Iterative Learning Control", Archives of Control Sciences 30(1), 2020):
standard ILC, BEA and COILC on the PUMA 560, and Fig. 6 — the maximum
error per trial of each method — drawn with matplotlib when installed.

Run: python examples/python/paper.py [--out fig6.png]
"""

import argparse
import pathlib

import coilc

HERE = pathlib.Path(__file__).resolve().parent
PAPER = HERE.parents[1] / "crates" / "coilc" / "experiments" / "paper.toml"

ap = argparse.ArgumentParser(description="the paper's experiment")
ap.add_argument("--out", default="fig6.png", help="figure file (needs matplotlib)")
args = ap.parse_args()

exp = coilc.Experiment.from_toml(str(PAPER))
print(exp.check()["name"], "—", len(exp.check()["parts"]), "parts")
res = exp.run(progress=True)
print(f"ran in {res.wall_time_s:.2f} s")
mu = exp.check()["mu_rad"]
for r in res.runs():
    if r["main"]:
        print(f"{r['method']:>8}: first accurate trial {r['first_accurate_trial']}, "
              f"robot time {r['robot_time_s']:.3f} s")

try:
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
except ImportError:
    print("matplotlib is not installed: no figure (pip install matplotlib)")
else:
    fig, ax = plt.subplots(figsize=(6, 4))
    for method in ("standard", "bea", "coilc"):
        m = res.metrics(method)
        ax.semilogy(m["trial"], m["max_error_rad"], marker=".", label=method)
    ax.axhline(mu, color="k", lw=0.8, ls="--", label="μ")
    ax.set_xlabel("trial")
    ax.set_ylabel("max ‖e(t)‖ (rad)")
    ax.set_title("Fig. 6: maximum error per trial")
    ax.legend()
    fig.tight_layout()
    fig.savefig(args.out, dpi=120)
    print("wrote", args.out)
