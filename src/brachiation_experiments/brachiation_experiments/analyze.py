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
from brachiation_experiments.analysis import compute_metrics
from brachiation_experiments.bag_analysis import run_data_from_bag
from brachiation_experiments.bagio import BagError, bag_is_unfinished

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


def format_metrics_table(metrics: dict) -> str:
    """A readable multi-line table of a :func:`~.analysis.compute_metrics` result."""
    lines = [f"run: {_number(metrics.get('duration_s'), '.3f')} s, "
             f"{metrics.get('samples', '-')} samples"]
    header = ''.join(f'{name}'.rjust(_COLUMN_WIDTH) for name in STATE_NAMES)
    lines.append(f"{'per state (x1..x6)':<{_LABEL_WIDTH}}{header}")
    lines.append(f"{'':<{_LABEL_WIDTH}}" + ''.join(f'[{u}]'.rjust(_COLUMN_WIDTH)
                                                   for u in STATE_UNITS))
    lines.append(_row('RMSE', metrics['rmse']))
    lines.append(_row('RMSE steady', metrics['rmse_steady']))
    estimation = metrics.get('estimation_rmse')
    lines.append(_row('estimation RMSE', estimation) if estimation is not None
                 else f"{'estimation RMSE':<{_LABEL_WIDTH}}(no state estimates)")
    lines.append('')
    lines.append('settling time (all angles within the band, per setpoint segment):')
    for k, value in enumerate(metrics['settling_time_s'], start=1):
        text = 'not settled' if value is None else f'{_number(value, ".3f")} s'
        lines.append(f'  segment {k}: {text}')
    lines.append('')
    lines.append(f"{'inputs':<{_LABEL_WIDTH}}{'T1'.rjust(_COLUMN_WIDTH)}"
                 f"{'T2'.rjust(_COLUMN_WIDTH)}")
    lines.append(_row('u_peak [N*m]', metrics['u_peak'], '.4g'))
    lines.append(_row('u_energy [N^2*m^2*s]', metrics['u_energy'], '.4g'))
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
    lines.append(f"{'unactuated converged':<{_LABEL_WIDTH}}"
                 f"{'yes' if metrics['unactuated_converged'] else 'no'}")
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
    parser.add_argument('bag', type=Path, help='rosbag2 bag directory (MCAP or sqlite3)')
    parser.add_argument('--json', action='store_true', help='print the metrics as JSON')
    parser.add_argument('--torque-limits', type=float, nargs=2, default=(200.0, 300.0),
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
