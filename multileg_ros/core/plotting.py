"""The paper's Fig. 2 and Fig. 3 layouts (matplotlib is imported lazily, with the Agg backend).

A *run* here is any object with ``label``, ``time``, ``joint_angles`` and ``head_speed``:
:class:`RunSeries` built from a simulation result or a bag.
"""

from dataclasses import dataclass

import numpy as np

from multileg_ros.core.analysis import reported_joints

__all__ = ['RunSeries', 'save_figures', 'plot_joint_angles', 'PANEL_LETTERS']

PANEL_LETTERS = 'ABCDEFGHIJKLMNOPQRSTUVWXYZ'


@dataclass
class RunSeries:
    """Sampled series of one run, as the figures need them."""

    label: str
    time: np.ndarray
    joint_angles: np.ndarray
    head_speed: np.ndarray

    @classmethod
    def from_result(cls, result, label=None):
        return cls(label or result.gait_name, result.time, result.joint_angles,
                   result.head_speed)


def _pyplot():
    import matplotlib
    matplotlib.use('Agg')
    import matplotlib.pyplot as plt
    return plt


def plot_joint_angles(run, axes=None):
    """Plot phi_1, phi_mid and phi_{N-1} of one run against time on ``axes``."""
    if axes is None:
        _, axes = _pyplot().subplots(figsize=(8, 3))
    if not isinstance(run, RunSeries):
        run = RunSeries.from_result(run)
    for joint in reported_joints(run.joint_angles.shape[-1] + 1):
        axes.plot(run.time, run.joint_angles[:, joint - 1], lw=0.8, label=f'$\\phi_{{{joint}}}$')
    axes.set_ylabel('joint angle [rad]')
    axes.legend(loc='upper left', ncol=3, fontsize='small')
    return axes


def _figure(runs, draw, ylabel, title):
    plt = _pyplot()
    height = 2.4 * len(runs) + 0.6
    fig, axes = plt.subplots(len(runs), 1, figsize=(8, height), sharex=True, squeeze=False)
    # Fixed margins in inches (a layout engine costs more than the drawing).
    fig.subplots_adjust(left=0.9 / 8, right=1 - 0.15 / 8, bottom=0.5 / height,
                        top=1 - 0.55 / height, hspace=0.35)
    for letter, run, ax in zip(PANEL_LETTERS, runs, axes[:, 0]):
        draw(run, ax)
        ax.set_ylabel(ylabel)
        ax.set_title(f'{letter}: {run.label}', loc='left', fontsize='medium')
        ax.grid(alpha=0.3)
    axes[-1, 0].set_xlabel('time $t^*$')
    fig.suptitle(title)
    return fig


def save_figures(runs, out_dir, image_format='png'):
    """Write ``fig2.<format>`` (joint angles) and ``fig3.<format>`` (head speed) to ``out_dir``.

    Returns
    -------
    list of pathlib.Path
        The files written.
    """
    from pathlib import Path
    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    plt = _pyplot()
    fig2 = _figure(runs, plot_joint_angles, 'joint angle [rad]',
                   'Fig. 2: joint angles')
    fig3 = _figure(runs, lambda run, ax: ax.plot(run.time, run.head_speed, lw=0.8),
                   'head speed', 'Fig. 3: head speed $\\sqrt{\\dot x_h^2 + \\dot y_h^2}$')
    paths = [out_dir / f'fig2.{image_format}', out_dir / f'fig3.{image_format}']
    for fig, path in zip((fig2, fig3), paths):
        fig.savefig(path, dpi=120)
        plt.close(fig)
    return paths
