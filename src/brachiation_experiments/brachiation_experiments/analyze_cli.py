"""``brachiation-analyze``: the metrics of a recorded run, as a table or as JSON.

``brachiation-analyze run1`` reads the bag (see :mod:`.bag_analysis` for the topics), computes
:func:`~.analysis.compute_metrics` and prints a table; ``--json`` prints the metrics dict instead
(non-finite numbers as ``null``). Exit status: 0 on success, 2 when the bag cannot be read or
lacks a required topic (the message names it).

A bag whose recorder died before closing it (no ``metadata.yaml``) is refused with a hint;
``--reindex`` rebuilds it first (``bagio.reindex_bag``: every complete chunk, at most the last
quarter second lost) and then analyses it.
"""
from __future__ import annotations

import json
import math
import sys
from pathlib import Path

from brachiation_common.cli import command_parser
from brachiation_experiments.analysis import SETTLING_BAND, STEADY_WINDOW_S, compute_metrics
from brachiation_experiments.bag_analysis import run_data_from_bag
from brachiation_experiments.bagio import BagError, bag_directory, bag_is_unfinished
from brachiation_model import TORQUE_LIMITS

STATE_NAMES = ('th1', 'th1_dot', 'th2', 'th2_dot', 'th3', 'th3_dot')
STATE_UNITS = ('rad', 'rad/s', 'rad', 'rad/s', 'rad', 'rad/s')
_LABEL_WIDTH = 22
_COLUMN_WIDTH = 11


def _number(value, fmt: str = '.4g') -> str:
    if value is None:
        return '-'
    if isinstance(value, float) and not math.isfinite(value):
        return str(value)
    return format(value, fmt)


def _row(label: str, values, fmt: str = '.3e') -> str:
    cells = ''.join(_number(v, fmt).rjust(_COLUMN_WIDTH) for v in values)
    return f'{label:<{_LABEL_WIDTH}}{cells}'


def _steady_lines(metrics: dict) -> list[str]:
    """``RMSE steady`` row, or why there is no steady-state figure (segments shorter than the
    window: the figure would be the whole segment's RMSE)."""
    windows = metrics.get('steady_window_s') or []
    full = max(windows, default=0.0)
    short = [k for k, w in enumerate(windows, start=1) if w < STEADY_WINDOW_S - 1e-9]
    if windows and len(short) == len(windows):
        lengths = ', '.join(f'{w:.1f}' for w in windows)
        return [f"{'RMSE steady':<{_LABEL_WIDTH}}not measured: every setpoint segment "
                f'({lengths} s) is shorter than the {STEADY_WINDOW_S:g} s steady window']
    lines = [_row('RMSE steady', metrics['rmse_steady'])]
    if short:
        lines.append(f"{'':<{_LABEL_WIDTH}}(segments {', '.join(map(str, short))} are shorter "
                     f'than the {STEADY_WINDOW_S:g} s window: counted whole)')
    elif windows:
        lines[0] += f'   (last {full:g} s of each segment)'
    return lines


def _passive_line(metrics: dict) -> str:
    last = metrics.get('unactuated_last_second')
    verdict = 'yes' if metrics['unactuated_converged'] else 'no'
    if not last:
        return f"{'passive joint at rest':<{_LABEL_WIDTH}}{verdict}"
    return (f"{'passive joint at rest':<{_LABEL_WIDTH}}{verdict}: over the last 1 s "
            f"|θ3 − θ3d| ≤ {last['angle_error_max']:.1e} rad, |θ̇3| ≤ {last['rate_max']:.1e} "
            f'rad/s (both < {SETTLING_BAND:g} for yes)')


def _swing_lines(metrics: dict) -> list[str]:
    """The traverse of a ladder run: swings completed and one line per swing."""
    swings = metrics.get('swings') or []
    lines = [f"swings completed: {metrics.get('swings_completed', 0)} of {len(swings)}"
             + (f"; cost of transport {metrics['cost_of_transport']:.3f}"
                if isinstance(metrics.get('cost_of_transport'), float)
                and math.isfinite(metrics['cost_of_transport']) else ''),
             f"  {'swing':<7}{'bars':<9}{'result':<16}{'time [s]':>9}{'peak |T| [N*m]':>16}"
             f"{'impact loss [J]':>17}{'tracking RMSE [rad]':>21}"]
    for swing in swings:
        result = 'caught' if swing['success'] else (swing.get('failure') or 'failed')
        lines.append(f"  {swing['index'] + 1:<7}{swing['from_bar']}->{swing['to_bar']:<6}"
                     f"{result:<16}{swing['duration_s']:>9.2f}{swing['peak_torque']:>16.1f}"
                     f"{swing['impact_loss_j']:>17.3f}{_number(swing['tracking_rmse'], '.3f'):>21}")
    return lines


def format_metrics_table(metrics: dict) -> str:
    """A readable multi-line table of a :func:`~.analysis.compute_metrics` result.

    A run judged against a reference trajectory (a brachiation traverse, ``judged_against ==
    'reference'``) shows the tracking RMSE and its swings instead of the regulation figures.
    """
    tracking = metrics.get('judged_against') == 'reference'
    lines = [f"run: {_number(metrics.get('duration_s'), '.3f')} s, "
             f"{metrics.get('samples', '-')} samples"
             + (", judged against the controller's reference trajectory" if tracking else '')]
    header = ''.join(f'{name}'.rjust(_COLUMN_WIDTH) for name in STATE_NAMES)
    lines.append(f"{'per state (x1..x6)':<{_LABEL_WIDTH}}{header}")
    lines.append(f"{'':<{_LABEL_WIDTH}}" + ''.join(f'[{u}]'.rjust(_COLUMN_WIDTH)
                                                   for u in STATE_UNITS))
    if tracking:
        lines.append(_row('tracking RMSE', metrics['rmse']))
    else:
        lines.append(_row('RMSE', metrics['rmse']))
        lines += _steady_lines(metrics)
    estimation = metrics.get('estimation_rmse')
    lines.append(_row('estimation RMSE', estimation) if estimation is not None
                 else f"{'estimation RMSE':<{_LABEL_WIDTH}}(no state estimates)")
    lines.append('')
    if tracking:
        lines += _swing_lines(metrics)
    else:
        lines.append(f'settling time (all angles within {SETTLING_BAND:g} rad of the setpoint, '
                     'per setpoint segment):')
        for k, value in enumerate(metrics['settling_time_s'], start=1):
            text = 'not settled' if value is None else f'{_number(value, ".3f")} s'
            lines.append(f'  segment {k}: {text}')
    lines.append('')
    lines.append(f"{'inputs':<{_LABEL_WIDTH}}{'T1'.rjust(_COLUMN_WIDTH)}"
                 f"{'T2'.rjust(_COLUMN_WIDTH)}")
    lines.append(_row('u_peak [N*m]', metrics['u_peak'], '.4g'))
    lines.append(_row('u_effort [N^2*m^2*s]', metrics['u_effort'], '.4g'))
    lines.append(f"{'chatter fraction':<{_LABEL_WIDTH}}"
                 f"{_number(100.0 * metrics['chatter_fraction'], '.2f')} % of ticks")
    lines.append('')
    riccati = metrics.get('riccati')
    if riccati is None:
        lines.append(f"{'Riccati':<{_LABEL_WIDTH}}(no controller status)")
    else:
        lines.append(f"{'Riccati':<{_LABEL_WIDTH}}{riccati['solves']} solves, "
                     f"{riccati['failures']} failures, solve time p50 "
                     f"{_number(riccati['solve_time_us_p50'], '.1f')} us, p99 "
                     f"{_number(riccati['solve_time_us_p99'], '.1f')} us")
    if not tracking:
        lines.append(_passive_line(metrics))
    return '\n'.join(lines)


def _json_safe(value):
    """``value`` with NaN/Inf replaced by None (strict JSON)."""
    if isinstance(value, float):
        return value if math.isfinite(value) else None
    if isinstance(value, dict):
        return {key: _json_safe(item) for key, item in value.items()}
    if isinstance(value, (list, tuple)):
        return [_json_safe(item) for item in value]
    return value


def main(argv: list[str] | None = None) -> int:
    """Entry point of ``brachiation-analyze``."""
    parser = command_parser('brachiation-analyze', __doc__, [
        ('brachiation-analyze out/demo/bag', 'the metrics table of a recorded run'),
        ('brachiation-analyze out/demo/bag --json', 'the same as JSON'),
        ('brachiation-analyze out/crashed/bag --reindex', 'recover an unfinished bag first')])
    parser.add_argument('bag', type=Path, help='rosbag2 bag directory (MCAP or sqlite3), or the '
                        'run directory that holds it as bag/')
    parser.add_argument('--json', action='store_true', help='print the metrics as JSON')
    parser.add_argument('--torque-limits', type=float, nargs=2, default=TORQUE_LIMITS,
                        metavar=('T1', 'T2'), help='actuator limits [N*m] (chatter metric)')
    parser.add_argument('--namespace', default='',
                        help="namespace the run's topics were recorded in")
    parser.add_argument('--reindex', action='store_true',
                        help='rebuild an unfinished bag (its recorder died) before analysing it')
    args = parser.parse_args(argv)
    limits = args.torque_limits
    if not all(math.isfinite(v) and 0.0 < v <= 1e6 for v in limits):
        print(f'brachiation-analyze: --torque-limits must be in (0, 1e6] N*m, got {limits}',
              file=sys.stderr)
        return 2
    if bag_is_unfinished(args.bag):
        if not args.reindex:
            print(f'brachiation-analyze: {args.bag} is unfinished (no metadata.yaml: its '
                  'recorder died); recover it with --reindex', file=sys.stderr)
            return 2
        from brachiation_experiments.recorder import reindex_main

        code = reindex_main('brachiation-analyze', args.bag)
        if code:
            return code
    try:
        args.bag = bag_directory(args.bag)
        run = run_data_from_bag(args.bag, tuple(args.torque_limits), namespace=args.namespace)
    except BagError as error:
        print(f'brachiation-analyze: {error}', file=sys.stderr)
        return 2
    metrics = compute_metrics(run)
    if args.json:
        print(json.dumps(_json_safe(metrics), indent=2, allow_nan=False))
    else:
        print(f'{args.bag}')
        print(format_metrics_table(metrics))
    return 0


if __name__ == '__main__':
    sys.exit(main())
