"""Merges the place database did not take (a full or read-only disk): kept in order, each with the place model it
produced, and saved again until the database takes them, so that a fault of the disk loses no base point."""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

from spm.graph import SceneGraph


@dataclass(frozen=True)
class PendingSave:
    place: str
    graph: SceneGraph
    base_point: int
    base_pose: Sequence[float]


class PendingSaves:
    """The merges not stored yet, oldest first. flush() saves them in order, as they would have been saved, and
    stops at the first that fails (the later ones wait behind it)."""

    def __init__(self):
        self.items: list[PendingSave] = []
        self.last_error: str | None = None

    def __len__(self) -> int:
        return len(self.items)

    def add(self, place: str, graph: SceneGraph, base_point: int, base_pose: Sequence[float]) -> None:
        self.items.append(PendingSave(place, graph.copy(), int(base_point), tuple(base_pose)))

    def flush(self, db, errors: tuple[type[BaseException], ...] = (ValueError, OSError)) -> list[PendingSave]:
        """Save the pending merges in order into db (PlaceDatabase.save, one scene model each); the ones saved now.
        On an error of the kinds given, the rest stay pending and last_error says why."""
        saved = []
        while self.items:
            item = self.items[0]
            try:
                db.save(item.place, item.graph, scene_models=1, base_point=item.base_point, base_pose=item.base_pose)
            except errors as err:
                self.last_error = " ".join(str(err).split())
                break
            saved.append(self.items.pop(0))
        if not self.items:
            self.last_error = None
        return saved
