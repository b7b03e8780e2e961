"""Which plans may move the robot (pure, no rclpy): the hybrid_controller node's plan authority.

A plan moves the robot only when both its halves (trajectory, force plan) arrived, the trajectory
node reported it ACCEPTED, and its plan id's session (``ros_contract.plan_session``) is the session
of this graph's trajectory node, which the controller asks by service. A plan of another session (a
replayed bag, a second graph, a restarted trajectory node's old plans) is refused and never moves
the robot; an accepted plan whose session cannot be confirmed within ``authority_timeout_s`` is
refused too. Waiting halves are bounded (``max_waiting``, the oldest go first: replays cannot fill
memory); an accepted plan still missing a half after ``incomplete_after_s`` is reported once.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field

from corhda_ros import ros_contract as rc

MAX_WAITING_HALVES = 64


@dataclass
class Expired:
    """What :meth:`PlanAuthority.expire` found: plans refused, halves missing, whether to ask the session."""

    refused: list[tuple[int, int]] = field(default_factory=list)       # (plan id, its session)
    incomplete: list[tuple[int, float, list[str]]] = field(default_factory=list)   # (plan id, age s, missing)
    ask_session: bool = False


class PlanAuthority:
    def __init__(self, session_of: Callable[[int], int] = rc.plan_session, max_waiting: int = MAX_WAITING_HALVES,
                 authority_timeout_s: float = 5.0, incomplete_after_s: float = 1.0) -> None:
        self._session_of = session_of
        self.max_waiting = int(max_waiting)
        self.authority_timeout_s = float(authority_timeout_s)
        self.incomplete_after_s = float(incomplete_after_s)
        self.session: int | None = None            # the trajectory node session plans are taken from
        self.foreign_sessions: set[int] = set()
        self.refused = 0
        self._halves: dict[str, dict[int, object]] = {"trajectory": {}, "force plan": {}}
        self._accepted: dict[int, float] = {}      # plan id -> time its ACCEPTED status arrived
        self._incomplete_reported: set[int] = set()

    @property
    def waiting(self) -> bool:
        """Accepted plans wait for their session or a half (the caller runs :meth:`expire`)."""
        return bool(self._accepted)

    def add_half(self, half: str, plan_id: int, msg: object) -> None:
        """A TrajectoryChunk ("trajectory") or ForcePlanChunk ("force plan") arrived."""
        store = self._halves[half]
        store[int(plan_id)] = msg
        while len(store) > self.max_waiting:
            del store[next(iter(store))]

    def accept(self, plan_id: int, now: float) -> str:
        """The trajectory node reported ``plan_id`` ACCEPTED: "refused" (a foreign session), "ask" (the
        session is not confirmed yet: ask it), else "ok" (:meth:`take` may hand it out)."""
        pid = int(plan_id)
        session = self._session_of(pid)
        if session in self.foreign_sessions:
            self.refuse(pid)
            return "refused"
        self._accepted[pid] = now
        return "ok" if session == self.session else "ask"

    def reject(self, plan_id: int) -> None:
        """The trajectory node rejected it: its halves are dropped."""
        for store in self._halves.values():
            store.pop(int(plan_id), None)

    def refuse(self, plan_id: int) -> None:
        self._accepted.pop(plan_id, None)
        self.reject(plan_id)
        self.refused += 1

    def on_session(self, session: int) -> tuple[bool, list[tuple[int, int]]]:
        """The trajectory node's session answered: (changed, [(plan id, session) refused]); accepted
        plans of other sessions are refused, the old session of a restarted node becomes foreign."""
        changed = session != self.session
        if changed:
            if self.session is not None:
                self.foreign_sessions.add(self.session)      # the trajectory node restarted
            self.session = session
        refused = []
        for pid in list(self._accepted):
            s = self._session_of(pid)
            if s != self.session:
                self.foreign_sessions.add(s)
                self.refuse(pid)
                refused.append((pid, s))
        return changed, refused

    def ready(self) -> list[int]:
        """Accepted plans of this session whose halves are both here."""
        return [pid for pid in self._accepted if self._session_of(pid) == self.session
                and all(pid in store for store in self._halves.values())]

    def take(self, plan_id: int) -> tuple[object, object] | None:
        """(trajectory, force plan) of an authorised, complete plan, handed out once; else None."""
        pid = int(plan_id)
        if pid not in self.ready():
            return None
        self._accepted.pop(pid, None)
        return self._halves["trajectory"].pop(pid), self._halves["force plan"].pop(pid)

    def expire(self, now: float) -> Expired:
        out = Expired()
        self._incomplete_reported &= self._accepted.keys()
        for pid, t in list(self._accepted.items()):
            age = now - t
            if age > self.incomplete_after_s and pid not in self._incomplete_reported:
                missing = [name for name, store in self._halves.items() if pid not in store]
                if missing:
                    self._incomplete_reported.add(pid)
                    out.incomplete.append((pid, age, missing))
            s = self._session_of(pid)
            if s != self.session:
                if age > self.authority_timeout_s:
                    self.refuse(pid)
                    out.refused.append((pid, s))
                else:
                    out.ask_session = True
        return out
