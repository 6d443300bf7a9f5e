r"""Straight-line Python of a planar tree's ``x_dot``: the hot path, generated per robot.

:meth:`PlanarTree.x_dot_array <brachiation_model.planar_tree.PlanarTree.x_dot_array>` (numpy)
costs a few dozen small-array calls per evaluation; the hand-derived 3-link model is plain float
arithmetic. This module writes that plain arithmetic for any tree, from the same constants
(:math:`a_{kl}, b_{kl}, w_k, I_k, b_i`, signs, parents), and compiles it once:

1. absolute angles and rates :math:`\varphi_i = \varphi_{p(i)} + s_i q_i` (so
   :math:`\varphi = A q`), one ``cos`` / ``sin`` per link, differences by the angle-sum formulas;
2. :math:`M^\varphi` and :math:`P` entry by entry, skipping the pairs with
   :math:`a_{kl} = b_{kl} = 0` (links on different branches: the paper's ``M23 = 0``);
3. :math:`r^\varphi = A^{-T}(S u - b\dot q) - P\dot\varphi^2 - G^\varphi`, with the sparse
   :math:`(A^{-T}\tau)_k = s_k\tau_k - \sum_{p(i)=k} s_i\tau_i`;
4. an unrolled :math:`LDL^T` solve of :math:`M^\varphi\ddot\varphi = r^\varphi`, then
   :math:`\ddot q_i = s_i(\ddot\varphi_i - \ddot\varphi_{p(i)})`.

It is the same model written without arrays, so it agrees with the numpy path to rounding
(``test/test_planar_tree.py``). The source is kept on the function (``__source__``) for reading.
"""
from __future__ import annotations

import math

import numpy as np

__all__ = ['compile_x_dot', 'compile_jacobian_terms']


def _lit(value: float) -> str:
    return repr(float(value))


def _sum(terms) -> str:
    """``c1 * e1 + c2 * e2 ...`` from ``(coefficient, expression)`` pairs, zeros dropped."""
    out = []
    for coef, expr in terms:
        coef = float(coef)
        if coef == 0.0:
            continue
        sign = '-' if coef < 0.0 else '+'
        mag = abs(coef)
        out.append(f'{sign} {expr}' if mag == 1.0 else f'{sign} {_lit(mag)} * {expr}')
    if not out:
        return '0.0'
    text = ' '.join(out)
    return text[2:] if text.startswith('+ ') else '-' + text[2:]


def compile_x_dot(tree):
    """Return ``x_dot(x, u) -> ndarray (2N,)`` for ``tree`` as generated straight-line Python."""
    return _compile(tree, jacobian_terms=False)


def compile_jacobian_terms(tree):
    r"""Return ``terms(x, u) -> (M_phi, K_phi, D_phi)`` (three N x N nested tuples).

    :math:`K^\varphi = \partial c^\varphi/\partial\varphi + \partial G^\varphi/\partial\varphi
    + \partial(M^\varphi\ddot\varphi)/\partial\varphi` and :math:`D^\varphi =
    \partial c^\varphi/\partial\dot\varphi` at :math:`\ddot\varphi` of ``(x, u)``: entry by
    entry, off the diagonal :math:`K_{kl} = -M_{kl}\dot\varphi_l^2 + P_{kl}\ddot\varphi_l`,
    :math:`D_{kl} = 2P_{kl}\dot\varphi_l`, and on it
    :math:`K_{kk} = -\sum_{l\ne k}K_{kl} + g(w_{k1}\sin\varphi_k + w_{k2}\cos\varphi_k)`,
    :math:`D_{kk} = 0` (used by :meth:`PlanarTree.linearize`).
    """
    return _compile(tree, jacobian_terms=True)


def _compile(tree, jacobian_terms: bool):
    n = tree.n
    a, b, w, inertia = tree._a, tree._b, tree._w, tree.inertias
    sign = [tree.links[i].axis_sign for i in range(n)]
    g = tree.gravity
    lines = ['def generated(x, u):',
             '    if type(x) is _ndarray:', '        x = x.tolist()',
             '    if type(u) is _ndarray:', '        u = u.tolist()',
             '    ' + ', '.join(f'q{i}, v{i}' for i in range(n)) + (',' if n == 1 else '')
             + ' = x']
    if tree.m:
        lines.append('    ' + ', '.join(f'u{j}' for j in range(tree.m))
                     + (',' if tree.m == 1 else '') + ' = u')
    for i in range(n):
        p = tree.parents[i]
        s = '' if sign[i] > 0 else '-'
        lines.append(f'    f{i} = {s}q{i}' + (f' + f{p}' if p >= 0 else ''))
        lines.append(f'    o{i} = {s}v{i}' + (f' + o{p}' if p >= 0 else ''))
        lines.append(f'    c{i} = _cos(f{i})')
        lines.append(f'    s{i} = _sin(f{i})')
        lines.append(f'    oo{i} = o{i} * o{i}')
    nonzero = {}
    for k in range(n):
        for l in range(k + 1, n):
            if a[k, l] != 0.0 or b[k, l] != 0.0:
                nonzero[k, l] = True
                lines.append(f'    cd = c{l} * c{k} + s{l} * s{k}')
                lines.append(f'    sd = s{l} * c{k} - c{l} * s{k}')
                lines.append(f'    M{k}_{l} = ' + _sum(((a[k, l], 'cd'), (b[k, l], 'sd'))))
                lines.append(f'    P{k}_{l} = ' + _sum(((b[k, l], 'cd'), (-a[k, l], 'sd'))))
    # joint torques and r_phi
    act = {i: j for j, i in enumerate(tree.actuated)}
    for i in range(n):
        terms = [(1.0, f'u{act[i]}')] if i in act else []
        terms.append((-tree.damping[i], f'v{i}'))
        lines.append(f'    t{i} = ' + _sum(terms))
    for k in range(n):
        terms = [(sign[k], f't{k}')]
        terms += [(-sign[i], f't{i}') for i in range(n) if tree.parents[i] == k]
        for l in range(n):
            if (min(k, l), max(k, l)) in nonzero:   # P is antisymmetric: P_lk = -P_kl
                terms.append((-1.0 if k < l else 1.0, f'P{min(k, l)}_{max(k, l)} * oo{l}'))
        terms += [(g * w[k, 0], f'c{k}'), (-g * w[k, 1], f's{k}')]
        lines.append(f'    r{k} = ' + _sum(terms))
    # unrolled LDL^T of M_phi (symmetric; M_kl read from the upper triangle)

    def m_entry(i, j):
        i, j = min(i, j), max(i, j)
        if i == j:
            return _lit(a[i, i] + inertia[i])
        return f'M{i}_{j}' if (i, j) in nonzero else None

    known_l = {}
    for j in range(n):
        acc = [m_entry(j, j)]
        acc += [f'- L{j}_{k} * L{j}_{k} * d{k}' for k in range(j) if (j, k) in known_l]
        lines.append(f'    d{j} = ' + ' '.join(acc))
        for i in range(j + 1, n):
            parts = [m_entry(i, j)] if m_entry(i, j) else []
            parts += [f'- L{i}_{k} * L{j}_{k} * d{k}' for k in range(j)
                      if (i, k) in known_l and (j, k) in known_l]
            if parts:
                if parts[0].startswith('-'):
                    parts.insert(0, '0.0')
                known_l[i, j] = True
                lines.append(f'    L{i}_{j} = (' + ' '.join(parts) + f') / d{j}')
    for i in range(n):          # forward: L y = r
        lines.append(f'    y{i} = r{i}' + ''.join(f' - L{i}_{k} * y{k}' for k in range(i)
                                                if (i, k) in known_l))
    for i in reversed(range(n)):  # backward: D L^T z = y
        lines.append(f'    z{i} = y{i} / d{i}' + ''.join(f' - L{k}_{i} * z{k}'
                                                       for k in range(i + 1, n)
                                                       if (k, i) in known_l))
    if jacobian_terms:
        return _finish(tree, lines + _jacobian_lines(tree, nonzero, m_entry))
    out = []
    for i in range(n):
        p = tree.parents[i]
        s = '' if sign[i] > 0 else '-'
        acc = f'{s}(z{i} - z{p})' if p >= 0 else f'{s}z{i}'
        out += [f'v{i}', acc]
    lines.append('    return _array((' + ', '.join(out) + ',))')
    return _finish(tree, lines)


def _jacobian_lines(tree, nonzero, m_entry) -> list:
    """Lines computing ``K_phi``, ``D_phi`` and returning ``(M_phi, K_phi, D_phi)``."""
    n = tree.n
    w, g = tree._w, tree.gravity
    lines = []
    for k in range(n):
        off = []
        for l in range(n):
            if l == k or (min(k, l), max(k, l)) not in nonzero:
                continue
            pkl = f'P{k}_{l}' if k < l else f'(-P{l}_{k})'
            lines.append(f'    K{k}_{l} = -M{min(k, l)}_{max(k, l)} * oo{l} + {pkl} * z{l}')
            lines.append(f'    D{k}_{l} = 2.0 * {pkl} * o{l}')
            off.append(f'K{k}_{l}')
        grav = _sum(((g * w[k, 0], f's{k}'), (g * w[k, 1], f'c{k}')))
        lines.append(f'    K{k}_{k} = ' + (f'-({" + ".join(off)}) + ' if off else '') + grav)

    def entry(prefix, k, l):
        if k == l:
            return f'K{k}_{k}' if prefix == 'K' else '0.0'
        return f'{prefix}{k}_{l}' if (min(k, l), max(k, l)) in nonzero else '0.0'

    def matrix(fn):
        return '(' + ', '.join('(' + ', '.join(fn(k, l) for l in range(n)) + ',)'
                               for k in range(n)) + ',)'
    lines.append('    return (' + matrix(lambda k, l: m_entry(k, l) or '0.0') + ', '
                 + matrix(lambda k, l: entry('K', k, l)) + ', '
                 + matrix(lambda k, l: entry('D', k, l)) + ')')
    return lines


def _finish(tree, lines):
    source = '\n'.join(lines) + '\n'
    namespace = {'_cos': math.cos, '_sin': math.sin, '_array': np.array, '_ndarray': np.ndarray}
    exec(compile(source, f'<generated for {tree.name}>', 'exec'), namespace)   # noqa: S102
    fn = namespace['generated']
    fn.__source__ = source
    fn.__doc__ = f'Generated for the planar tree {tree.name!r} (brachiation_model.planar_codegen).'
    return fn
