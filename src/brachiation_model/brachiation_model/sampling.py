"""The one sample period of the loop, declared once (ROS-free).

The loop runs at one period :math:`T_s`: the simulator steps the plant over it,
the estimator predicts a gap in steps of at most it, the controller ticks (timer mode) and steps
its integral action by it. Each node exposes it under the name its users already pass
(``sim_node``: ``step_size`` [s]; ``estimator_node`` and ``controller_node``: ``rate`` [Hz] =
:math:`1/T_s`), and a scenario as ``control_period`` [s]; all of them are derived from
:data:`SAMPLE_PERIOD` (default, range, unit, meaning), by :func:`declared_period` and
:func:`declared_rate`. A lockstep run gives the three nodes the scenario's one value; nodes
started by hand with different values are reported by the estimator and the controller, which
see the samples' stamps (:class:`brachiation_common.period_check.PeriodCheck`).

Two values: the nodes' default :attr:`SamplePeriod.default` (2 ms, 500 Hz: the highest rate at
which the three node processes started by hand keep their period on a 2-core machine, issue 18;
README "Real time") and the paper's :attr:`SamplePeriod.paper` (1 ms), the period of every
scenario, study and traverse that does not give its own (the paper's runs, their metrics and
tables do not move with the nodes' default).
"""
from __future__ import annotations

from dataclasses import dataclass
from typing import Any

from .declaration import declared

__all__ = ['SamplePeriod', 'SAMPLE_PERIOD', 'declared_period', 'declared_rate']


@dataclass(frozen=True)
class SamplePeriod:
    """The declaration of the sample period :math:`T_s`.

    Attributes
    ----------
    default : float
        :math:`T_s` [s] of the nodes' parameters and of the cores' configurations (2 ms: three
        rclpy processes on 2 cores do not keep 1 ms; README "Real time").
    paper : float
        The paper's :math:`T_s` [s] (1 ms): the default ``control_period`` of a scenario and
        ``step_size`` of a traverse, so the offline reproduction runs keep the paper's period.
    low, high : float
        Inclusive range of :math:`T_s` [s]; as a rate, ``[1/high, 1/low]`` Hz.
    description : str
        What :math:`T_s` is; each use adds what it does with it.
    """

    default: float = 0.002
    paper: float = 0.001
    low: float = 1e-5
    high: float = 0.1
    description: str = "the loop's one sample period (the same for the simulator, the " \
                       'estimator and the controller of a run)'

    @property
    def default_rate(self) -> float:
        """:math:`1/T_s` [Hz]."""
        return _rate(self.default)

    @property
    def rate_range(self) -> tuple[float, float]:
        """The range of :math:`1/T_s` [Hz]."""
        return _rate(self.high), _rate(self.low)


def _rate(period: float) -> float:
    """``1 / period`` [Hz], rounded to 1e-9 Hz (``1 / 1e-5`` is 99999.99999999999 in floats)."""
    return round(1.0 / period, 9)


SAMPLE_PERIOD = SamplePeriod()
"""The loop's one sample period: every declaration of it derives from this."""


def declared_period(use: str, **options: Any) -> Any:
    """A dataclass field holding :math:`T_s` [s], declared from :data:`SAMPLE_PERIOD`;
    ``use``: what this setting does with it (appended to the description)."""
    return declared(SAMPLE_PERIOD.default, description=f'Ts, {SAMPLE_PERIOD.description}: {use}',
                    unit='s', low=SAMPLE_PERIOD.low, high=SAMPLE_PERIOD.high, **options)


def declared_rate(use: str, **options: Any) -> Any:
    """A dataclass field holding :math:`1/T_s` [Hz], declared from :data:`SAMPLE_PERIOD`;
    ``use`` as :func:`declared_period`."""
    return declared(SAMPLE_PERIOD.default_rate,
                    description=f'1/Ts, Ts being {SAMPLE_PERIOD.description}: {use}', unit='Hz',
                    low=SAMPLE_PERIOD.rate_range[0], high=SAMPLE_PERIOD.rate_range[1], **options)
