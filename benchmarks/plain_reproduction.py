"""The paper's reproduction as a plain script: dense equation (1), solve_ivp, two figures.

The whole-process yardstick of ``multileg reproduce``: what a user writes without this
project (numpy, scipy, matplotlib; the right-hand side of ``baselines.py``).

    python benchmarks/plain_reproduction.py --out DIR [--t-end 600]
"""

import argparse
from pathlib import Path
import sys

import numpy as np
from scipy.integrate import solve_ivp

sys.path.insert(0, str(Path(__file__).resolve().parent))
from baselines import DenseChain, wave_forces  # noqa: E402

GAITS = {'constant': (0.0, 1.1, 6.0, 0.0), 'direct': (1.1, 1.1, 6.0, 2 * np.pi / 10),
         'retrograde': (1.1, 1.1, 6.0, -2 * np.pi / 10)}


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument('--out', required=True)
    parser.add_argument('--t-end', type=float, default=600.0)
    args = parser.parse_args()
    import matplotlib
    matplotlib.use('Agg')
    import matplotlib.pyplot as plt
    chain = DenseChain()
    state0 = np.zeros(24)
    state0[2:12] = 0.01
    state0[3:12] -= np.cumsum(1e-9 * np.random.default_rng(0).standard_normal(9))
    time = np.arange(0.0, args.t_end + 1e-9, 0.05)
    runs = {}
    for name, wave in GAITS.items():
        solution = solve_ivp(lambda t, y: chain.derivative(y, wave_forces(t, 10, *wave)),
                             (0.0, args.t_end), state0, t_eval=time, rtol=1e-3, atol=1e-6)
        runs[name] = solution.y
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    for figure, label in (('fig2', 'joint angle'), ('fig3', 'head speed')):
        fig, axes = plt.subplots(3, 1, figsize=(8, 7.8), sharex=True)
        for ax, (name, y) in zip(axes, runs.items()):
            if figure == 'fig2':
                for j in (1, 5, 9):
                    ax.plot(time, y[1 + j] - y[2 + j], lw=0.8, label=f'phi{j}')
                ax.legend(loc='upper left', ncol=3, fontsize='small')
            else:
                ax.plot(time, np.hypot(y[12], y[13]), lw=0.8)
            ax.set_title(name, loc='left')
            ax.set_ylabel(label)
        fig.tight_layout()
        fig.savefig(out / f'{figure}.png', dpi=120)
        plt.close(fig)


if __name__ == '__main__':
    main()
