"""The rehearsal of the robot's launch file on the simulated robot (`./apes rehearse`): a scripted operator.

spm's explore_place.launch runs with sim:=true (the simulated camera on the Xtion's topics, the head's firmware in
simavr, the simulator moving the base on mission/next) and prompt:=topic; :class:`ScriptedOperator` is the operator.
It gives the go for the next base point (publishes its id on mission/next) each time the place model has merged
one more base point, and repeats it until the exploration starts there (a go sent before place_mission waits for it
is not lost). It counts every exploration started (exploration/command START) and those started without the
operator's go (any but at the first base point, where the robot stands at launch). The rehearse node
(apes_eval/nodes/rehearsal_operator) feeds it the messages; this class imports no ROS.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field

GO_REPEAT_S = 2.0  # a go is sent again this often until the exploration of its base point starts


@dataclass
class ScriptedOperator:
    """base_points: the mission's, in order. merged(count, now) and started(b) take the place model's count of
    merged base points (spm/graph) and each START; go(now) returns the base point to send on mission/next now, or
    None; finished: every base point merged."""

    base_points: Sequence[int]
    merged_at_start: int | None = None
    merged_count: int = 0
    starts: list[int] = field(default_factory=list)
    gos: list[int] = field(default_factory=list)
    explored_without_go: int = 0
    _go_due: tuple[int, float] | None = None

    def merged(self, count: int, now: float) -> None:
        if self.merged_at_start is None:
            self.merged_at_start = int(count)
        self.merged_count = int(count) - self.merged_at_start
        k = self.merged_count
        if 0 < k < len(self.base_points) and (self._go_due is None or self._go_due[0] != self.base_points[k]):
            if self.base_points[k] not in self.starts:
                self._go_due = (int(self.base_points[k]), now)

    def started(self, b: int) -> None:
        b = int(b)
        if not self.starts and b == self.base_points[0]:
            pass  # the robot stands at the first base point at launch
        elif b not in self.gos and b not in self.starts:  # a base point started again is not a new one
            self.explored_without_go += 1
        self.starts.append(b)
        if self._go_due is not None and self._go_due[0] == b:
            self._go_due = None

    def go(self, now: float) -> int | None:
        if self._go_due is None or now < self._go_due[1]:
            return None
        b, _ = self._go_due
        self._go_due = (b, now + GO_REPEAT_S)
        if b not in self.gos:
            self.gos.append(b)
        return b

    @property
    def finished(self) -> bool:
        return self.merged_count >= len(self.base_points)

    def summary(self, place_mission_starts: int, wall_s: float) -> dict:
        return {
            "base_points": [int(b) for b in self.base_points],
            "base_points_merged": int(self.merged_count),
            "explorations_started": list(self.starts),
            "gos": list(self.gos),
            "explored_without_go": int(self.explored_without_go),
            "place_mission_starts": int(place_mission_starts),
            "wall_s": round(float(wall_s), 1),
        }
