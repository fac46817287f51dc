"""Faults the simulator injects into a HIL run (`--inject KIND[:N][@K]`),
and the plan of which samples each one touches.  docs/hil.md lists what
the firmware must do about each."""

from __future__ import annotations

from dataclasses import dataclass


@dataclass
class Injection:
    kind: str
    at: int  # sample number
    count: int = 1
    seconds: float = 0.0


INJECTION_KINDS = {
    "drop-imu": "IMU_SAMPLE frames not sent (N at sample K): a sequence gap",
    "duplicate-imu": "IMU_SAMPLE(K) sent twice",
    "reorder-imu": "IMU_SAMPLE(K+1) sent before IMU_SAMPLE(K) (re-sequenced by the firmware: absorbed)",
    "late-imu": "a pause of S seconds (wall) before sample K: a timeout",
    "stale-encoder": "TT_ENCODER frames not sent (N from sample K)",
    "jump-encoder": "TT_ENCODER(K) one radian off",
    "unknown-frame": "a frame with an identifier the DBC does not have, at sample K",
    "malformed-frame": "an IMU_SAMPLE identifier with 8 bytes, at sample K",
}


def parse_injection(text: str) -> Injection:
    """KIND[:N or :SECONDS][@K], e.g. drop-imu:3@1000, late-imu:0.5@2000, jump-encoder@500."""
    kind, _, at = text.partition("@")
    kind, _, amount = kind.partition(":")
    if kind not in INJECTION_KINDS:
        raise ValueError(f"--inject {text!r}: unknown fault; allowed: {', '.join(INJECTION_KINDS)}")
    try:
        k = int(at) if at else 1000
        if kind == "late-imu":
            inj = Injection(kind, k, 1, float(amount) if amount else 1.5)
        else:
            inj = Injection(kind, k, int(amount) if amount else 1)
    except ValueError:
        raise ValueError(f"--inject {text!r}: expected KIND[:N][@K] with integers (seconds for late-imu)") from None
    if inj.at < 2 or inj.count < 1 or inj.count > 100000:
        raise ValueError(f"--inject {text!r}: K must be >= 2 and N in [1, 100000]")
    if kind == "late-imu" and not 0.0 <= inj.seconds <= 60.0:
        raise ValueError(f"--inject {text!r}: the pause S must lie in [0, 60] s")
    return inj


def spec_of(inj: Injection) -> str:
    return f"{inj.kind}:{inj.count}@{inj.at}"


def check_injections(injections: list[Injection], samples: int) -> None:
    """Every fault acts inside the run: samples K .. K+N-1 exist (and K+1 for
    reorder-imu, which sends K after its successor)."""
    for inj in injections:
        last = inj.at + inj.count - 1 + (1 if inj.kind == "reorder-imu" else 0)
        if last > samples:
            touched = f"samples {inj.at}..{last}" if last > inj.at else f"sample {inj.at}"
            raise ValueError(f"--inject {spec_of(inj)!r}: {touched} lie beyond the run's {samples} samples; "
                             f"allowed: K + N - 1 <= {samples}")


class InjectionPlan:
    """Which samples each fault touches, as sets the sending loop looks up."""

    def __init__(self, injections: list[Injection]):
        self.at_step: dict[int, list[Injection]] = {}
        for inj in injections:
            self.at_step.setdefault(inj.at, []).append(inj)
        self.drop_imu: set[int] = set()
        self.drop_encoder: set[int] = set()
        for inj in injections:
            if inj.kind == "drop-imu":
                self.drop_imu.update(range(inj.at, inj.at + inj.count))
            if inj.kind == "stale-encoder":
                self.drop_encoder.update(range(inj.at, inj.at + inj.count))
        self.jump_encoder = {i.at for i in injections if i.kind == "jump-encoder"}
        self.reorder_imu = {i.at for i in injections if i.kind == "reorder-imu"}
        self.duplicate_imu = {i.at for i in injections if i.kind == "duplicate-imu"}
        self.special = {i.at for i in injections if i.kind in ("late-imu", "unknown-frame", "malformed-frame")}
        self.touched = (self.drop_imu | self.drop_encoder | self.jump_encoder | self.reorder_imu | self.duplicate_imu
                        | self.special)  # the samples any fault touches

    @property
    def expected_missing(self) -> int:
        """Samples the firmware must fill: the dropped ones.  (A sample sent
        after its successor, reorder-imu, is put back in order by the
        firmware's reorder buffer: absorbed, not missing.)"""
        return len(self.drop_imu)
