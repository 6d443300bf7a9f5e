#!/usr/bin/env python3
"""Generic planar-tree model vs the hand-derived 3-link model, Pinocchio and MuJoCo (per call).

Usage: ``.venv/bin/python bench/bench_planar_tree.py`` (Pinocchio is optional: ``pip install
pin==4.1.0`` into another venv and run this file there with ``PYTHONPATH=src/brachiation_model``;
rows for a library that is not installed are skipped).

Per call, best of 5 repeats of 3000 calls, at one random state of the paper robot (and of the
5-link chain of config/robots/five_link.yaml, where the hand model does not exist):

- ``x_dot``: hand (``dynamics.x_dot``), ours generated (``PlanarTree.x_dot``), ours numpy
  (``PlanarTree.x_dot_array``), Pinocchio ``aba`` (+ our state packing), MuJoCo ``mj_forward``
  (+ state load / read-out);
- ``linearize``: hand, ours (generated terms + one solve; closed forms in numpy), Pinocchio ``computeABADerivatives``
  (+ friction column and state-space packing).

Exactness: max relative difference of each to the hand model over 200 random states. Prints
ratios to the hand model and the load average (the machine is shared: read ratios, not times).
"""
import os
import timeit
from pathlib import Path

import numpy as np

from brachiation_model import RobotParams, dynamics
from brachiation_model.planar_urdf import load_urdf
from brachiation_model.robots import load_robot

ROOT = Path(__file__).resolve().parents[1]


def per_call_us(fn, number=3000):
    return min(timeit.repeat(fn, number=number, repeat=5)) / number * 1e6


def pinocchio_functions(urdf_text, damping, selection):
    import pinocchio as pin
    model = pin.buildModelFromXML(urdf_text.replace('type="continuous"', 'type="revolute"'))
    data = model.createData()

    def x_dot(x, u):
        q, v = x[0::2], x[1::2]
        out = np.empty(len(x))
        out[0::2] = v
        out[1::2] = pin.aba(model, data, q, v, selection @ u - damping * v)
        return out

    def linearize(x, u):
        q, v = x[0::2], x[1::2]
        n = len(q)
        pin.computeABADerivatives(model, data, q, v, selection @ u - damping * v)
        minv = np.triu(data.Minv) + np.triu(data.Minv, 1).T
        jac = np.zeros((2 * n, 2 * n))
        jac[0::2, 1::2] = np.eye(n)
        jac[1::2, 0::2] = data.ddq_dq
        jac[1::2, 1::2] = data.ddq_dv - minv * damping[None, :]
        b_mat = np.zeros((2 * n, selection.shape[1]))
        b_mat[1::2] = minv @ selection
        return jac, b_mat

    return x_dot, linearize


def main():
    p = RobotParams()
    urdf = ROOT / 'config' / 'brachiation.urdf'
    tree = load_urdf(urdf)
    rng = np.random.default_rng(1)
    rows = {'x_dot': {'hand': lambda x, u: dynamics.x_dot(x, u, p), 'ours (generated)': tree.x_dot,
                      'ours (numpy)': tree.x_dot_array},
            'linearize': {'hand': lambda x, u: dynamics.linearize(x, u, p),
                          'ours (generated terms)': tree.linearize,
                          'ours (numpy)': tree.linearize_array}}
    try:
        pin_x_dot, pin_lin = pinocchio_functions(urdf.read_text(), tree.damping, tree.S)
        rows['x_dot']['pinocchio aba'] = pin_x_dot
        rows['linearize']['pinocchio derivatives'] = pin_lin
    except ImportError:
        print('(pinocchio not installed: its rows skipped)')
    try:
        from brachiation_model.mjcf import MujocoPlant
        plant = MujocoPlant(tree)

        def mj_x_dot(x, u):
            out = np.empty(6)
            out[0::2] = x[1::2]
            out[1::2] = plant.forward_dynamics(x, u)
            return out
        rows['x_dot']['mujoco mj_forward'] = mj_x_dot
    except ImportError:
        print('(mujoco not installed: its row skipped)')
    states = [(rng.uniform(-3, 3, 6), rng.uniform(-50, 50, 2)) for _ in range(200)]
    x, u = states[0]
    for kind, fns in rows.items():
        ref_fn = fns['hand']
        times = {name: per_call_us(lambda: fn(x, u)) for name, fn in fns.items()}
        base = times['hand']
        print(f'\n{kind} (paper robot, N = 3)')
        for name, fn in fns.items():
            worst = 0.0
            for xs, us in states:
                got, ref = fn(xs, us), ref_fn(xs, us)
                for a, b in (zip(got, ref) if kind == 'linearize' else ((got, ref),)):
                    worst = max(worst, float(np.max(np.abs(a - b))
                                             / max(1.0, float(np.max(np.abs(b))))))
            t = times[name]
            print(f'  {name:24s} {t:8.2f} us  {t / base:6.2f} x hand   max rel diff {worst:.1e}')
    five = load_robot('five_link').tree
    x5, u5 = five.state(rng.uniform(-1, 1, 5), rng.uniform(-1, 1, 5)), rng.uniform(-1, 1, 3)
    print('\n5-link chain (no hand model): per call')
    for name, fn in (('x_dot generated', five.x_dot), ('x_dot numpy', five.x_dot_array),
                     ('linearize generated terms', five.linearize),
                     ('linearize numpy', five.linearize_array)):
        print(f'  {name:24s} {per_call_us(lambda: fn(x5, u5)):8.2f} us')
    print(f'\nload average {os.getloadavg()}')


if __name__ == '__main__':
    main()
