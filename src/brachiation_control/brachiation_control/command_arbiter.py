"""Which of two controllers on one command topic commands: the policy, ROS-free (standard library).

Two ``controller_node`` s writing ``effort_controller/commands`` fight over the robot (issue 22:
two of them with different setpoints fought for 20 s, with no warning). The graph shows the
second writer (:mod:`brachiation_common.writer_watch`); :class:`CommandArbiter` decides, from
what this controller can see, whether it commands or *yields* (computes, publishes its status,
but sends no command) while another writes.

The rule: **the later-started controller yields; the one that was there first keeps
commanding.** Each controller has a :class:`CommandClaim`: the wall time it started and a unique
id (host, process, node). While another writer is on its command topic it sends its claim
(the node puts it on ``/diagnostics``, re-sent every graph look) and hears the others'. Then:

- no other writer: command (and a yielding controller resumes once the other is gone);
- a claim older than ours heard within ``claim_timeout``: yield;
- every other writer accounted for by a later claim: command (they yield);
- a writer without a claim (not heard yet, or not one of ours, e.g. a ``ros2 topic pub``): the
  graph order decides. If it was already there at this controller's first look at the graph, it
  came first: yield. If it appeared later, it is the later one: keep commanding (its claim, if
  it has one, confirms this within a graph look or two). A writer once shown older by its
  claim stays the older one for the episode (its claims lost or late do not start a fight).

Ties of start time are broken by the id, so two controllers always agree on which is older.
Two of ours started within one graph look of each other may both yield until their claims
cross (one look, 0.5 s), then the older one commands again.
"""
from __future__ import annotations

from dataclasses import dataclass
from typing import Optional

__all__ = ['CommandClaim', 'CommandArbiter', 'CLAIM_TIMEOUT']

CLAIM_TIMEOUT = 2.0   # s: a claim not heard again for this long is forgotten


@dataclass(frozen=True, order=True)
class CommandClaim:
    """A controller's claim to the command topic: ``since`` [s, wall clock] it started, and an
    ``ident`` unique to it. Ordered by ``(since, ident)``: the smaller is the older one."""

    since: float
    ident: str


class CommandArbiter:
    """Commands or yields, given the other writers seen and the claims heard (module docstring).

    Parameters
    ----------
    own : CommandClaim
        This controller's claim.
    claim_timeout : float
        Seconds (of the ``now`` passed in) after which a claim not heard again is forgotten.

    Attributes
    ----------
    yielding : bool
        True while another controller commands: send no command.
    reason : str
        Why it yields (empty while it commands).
    """

    def __init__(self, own: CommandClaim, claim_timeout: float = CLAIM_TIMEOUT) -> None:
        if not claim_timeout > 0.0:
            raise ValueError(f'claim_timeout must be > 0 s, got {claim_timeout}')
        self.own = own
        self.claim_timeout = float(claim_timeout)
        self.yielding = False
        self.reason = ''
        self.others = 0
        self._claims: dict[str, tuple[float, CommandClaim]] = {}
        self._looked = False          # the graph was looked at once
        self._came_first: Optional[bool] = None   # an unclaimed writer predates us (episode)

    def on_claim(self, now: float, claim: CommandClaim) -> None:
        """Another controller's claim, heard at ``now`` (our own is ignored)."""
        if claim.ident != self.own.ident:
            self._claims[claim.ident] = (float(now), claim)

    def on_writers(self, now: float, others: int) -> Optional[str]:
        """The number of *other* writers on the command topic seen at ``now``.

        Returns a log line when the decision changes (yield starts or ends), else None.
        """
        first_look = not self._looked
        self._looked = True
        self.others = int(others)
        self._claims = {k: v for k, v in self._claims.items()
                        if now - v[0] <= self.claim_timeout}
        if self.others <= 0:
            self._came_first = None
            return self._decide(False, '')
        if self._came_first is None:      # a new episode: who was there first?
            self._came_first = first_look
        claims = [claim for _, claim in self._claims.values()]
        older = sorted(c for c in claims if c < self.own)
        younger = [c for c in claims if c > self.own]
        if older:
            self._came_first = True      # for the episode, even if its claims stop coming
            return self._decide(True, f'a controller started before this one ({older[0].ident})'
                                ' commands')
        if len(younger) >= self.others:
            return self._decide(False, '')
        if self._came_first:
            return self._decide(True, 'another writer was on the command topic before this '
                                'controller started')
        return self._decide(False, '')

    def _decide(self, yielding: bool, reason: str) -> Optional[str]:
        changed = yielding != self.yielding
        self.yielding, self.reason = yielding, reason
        if not changed:
            return None
        if yielding:
            return (f'yielding: {reason}; this controller sends no command while it does '
                    '(two controllers must not fight over the robot)')
        return 'commanding again: no other controller commands'
