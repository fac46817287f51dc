"""The HIL turntable: the firmware's TT_COMMANDs applied at fixed steps.

A command issued while processing sample k acts from step k + latency (the
initial command, issued before the first sample, from step 1).  A fixed
latency in steps keeps a run repeatable bit for bit whatever the scheduling
of the processes."""

from __future__ import annotations

from collections import deque

import numpy as np

from ...sim import scenario as sc
from ...sim.turntable import Command, CommandFollower, SchemePlan, TurntableState
from .errors import HilError


class CommandSchedule:
    """The HIL turntable's per-step accelerations: firmware commands applied at
    fixed steps by a CommandFollower (the same planner as the SIL schemes)."""

    def __init__(self, scenario: sc.Scenario, latency: int):
        self.step_s = scenario.step_s
        self.latency = latency
        self.initial_angle_rad = SchemePlan(scenario.turntable, self.step_s).initial_angle_rad
        self._state = TurntableState(self.initial_angle_rad, 0.0)
        self.follower = CommandFollower(scenario.turntable, self.step_s, self._state)
        self._pending: dict[int, list[Command]] = {}
        self._computed: deque[float] = deque()
        self._computed_first = 1
        self._next = 1
        self.applied: list[tuple[int, Command]] = []
        self.known_through = 0  # every command acting at a step <= this is in
        self._initial_seen = False
        self.issued: set[int] = set()  # the steps commands were issued at (one at most per step)

    @property
    def has_initial_command(self) -> bool:
        """The firmware's start-up command (issued at step 0) is in."""
        return self._initial_seen

    def add(self, issued_at: int, command: Command) -> int:
        self.issued.add(issued_at)
        if issued_at == 0:
            self._initial_seen = True
        step = 1 if issued_at == 0 else issued_at + self.latency
        if step < self._next:
            raise HilError(f"turntable command issued at step {issued_at} arrived too late (step {step} generated)")
        self._pending.setdefault(step, []).append(command)
        return step

    def _advance_one(self) -> float:
        s = self._next
        for cmd in self._pending.pop(s, []):
            self.follower.command(cmd)
            self.applied.append((s, cmd))
        a = float(self.follower.accelerations(1)[0])
        # the follower plans from the state the table has now: integrate it the
        # way propagate() does (omega + a T), so plans match the SIL bit for bit
        omega = self._state.omega_rad_s
        self._state.theta_rad = float(self._state.theta_rad) + omega * self.step_s + 0.5 * a * self.step_s * self.step_s
        self._state.omega_rad_s = omega + a * self.step_s
        self._next += 1
        return a

    def accelerations(self, first: int, n: int) -> np.ndarray:
        while self._computed_first < first and self._computed:
            self._computed.popleft()
            self._computed_first += 1
        while self._next < first + n:
            if self._next > self.known_through:
                raise HilError("turntable accelerations asked for before the commands that act on them are known")
            if not self.follower.busy and not self._pending:
                # nothing to do until first + n: a run of zeros, in one go
                count = first + n - self._next
                self._computed.extend([0.0] * count)
                self._next += count
                break
            self._computed.append(self._advance_one())
        offset = first - self._computed_first
        return np.array([self._computed[offset + i] for i in range(n)])
