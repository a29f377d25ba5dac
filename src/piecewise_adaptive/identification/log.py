"""JointLog: what a robot recorded, sample by sample: time, joint positions, velocities and torques."""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field

from piecewise_adaptive._typing import FloatArray


@dataclass(frozen=True)
class JointLog:
    """Samples of one recording, one row per sample and one column per joint (in ``joint_names`` order).

    ``t`` [s] strictly or loosely increasing as the recorder stamped it; ``q`` [rad or m]; ``v`` [rad/s or m/s],
    ``None`` where the log has no velocity (it is then derived from q); ``tau`` [N·m or N], the measured joint
    torque (torque sensors, or motor current times torque constant), gravity and friction included.
    ``source`` says where the samples came from (a path, a topic), for the identification's record; ``mode`` the
    working mode it was recorded in, if known; ``notes`` what the reader noted (e.g. where a bag's t counts from).
    """

    t: FloatArray
    q: FloatArray
    v: FloatArray | None
    tau: FloatArray
    joint_names: tuple[str, ...]
    source: str = ""
    mode: str | None = None
    notes: tuple[str, ...] = field(default=())

    @property
    def n_samples(self) -> int:
        """The number of samples N."""
        return int(self.t.shape[0])

    @property
    def n_joints(self) -> int:
        """The number of joints n."""
        return len(self.joint_names)

    def rows(self, start: int, stop: int) -> JointLog:
        """The samples ``start:stop`` as a log of their own."""
        return JointLog(self.t[start:stop], self.q[start:stop], None if self.v is None else self.v[start:stop],
                        self.tau[start:stop], self.joint_names, self.source, self.mode, self.notes)

    def reordered(self, names: Sequence[str]) -> JointLog:
        """The same samples with the columns in the order of ``names`` (a model's joints)."""
        index = [self.joint_names.index(n) for n in names]
        return JointLog(self.t, self.q[:, index], None if self.v is None else self.v[:, index], self.tau[:, index],
                        tuple(names), self.source, self.mode, self.notes)
