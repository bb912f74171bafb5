"""Per-tab mailboxes that hold only the latest message of each kind.

The node offers each camera frame it sends (at most camera_rate a second), outline and
status once, and the joint rows in batches; each tab's mailbox keeps the newest of each kind
until that tab's sender takes it. A tab that reads slowly (or not at all) therefore loses
frames, it never builds a queue, and offering never waits on any tab. Joint rows are the
exception that is kept in order, bounded by the plot window, since a plot needs every row it
shows. Used from the server's event loop thread only.
"""
from __future__ import annotations

import asyncio
from collections import Counter, deque

JOINTS = 'joints'


class Mailbox:
    def __init__(self, max_rows: int, max_replies: int = 20):
        self.latest: dict[str, object] = {}
        self.rows: deque = deque(maxlen=max_rows)
        self.replies: deque = deque(maxlen=max_replies)
        self.ready = asyncio.Event()
        self.dropped: Counter = Counter()
        self.sent: Counter = Counter()

    def put(self, kind: str, payload) -> None:
        if kind in self.latest:
            self.dropped[kind] += 1  # replaced before this tab took it
        self.latest[kind] = payload
        self.ready.set()

    def put_rows(self, rows) -> None:
        self.rows.extend(rows)
        self.ready.set()

    def reply(self, payload) -> None:
        self.replies.append(payload)
        self.ready.set()

    async def take(self):
        """Wait for something; return (replies, latest by kind, joint rows) and empty the box."""
        await self.ready.wait()
        self.ready.clear()
        replies, latest, rows = list(self.replies), self.latest, list(self.rows)
        self.replies.clear()
        self.rows.clear()
        self.latest = {}
        return replies, latest, rows


class Hub:
    """The mailboxes of the connected tabs, and what a newly opened tab is shown first."""

    def __init__(self, window_rows: int):
        self.window_rows = window_rows
        self.boxes: set[Mailbox] = set()
        self.snapshot: dict[str, object] = {}  # the latest of each kind, for a new tab
        self.window: deque = deque(maxlen=window_rows)

    def join(self) -> Mailbox:
        box = Mailbox(self.window_rows)
        for kind, payload in self.snapshot.items():
            box.put(kind, payload)
        box.put_rows(self.window)
        self.boxes.add(box)
        return box

    def leave(self, box: Mailbox) -> None:
        self.boxes.discard(box)

    def offer(self, kind: str, payload) -> None:
        self.snapshot[kind] = payload
        for box in self.boxes:
            box.put(kind, payload)

    def offer_rows(self, rows) -> None:
        self.window.extend(rows)
        for box in self.boxes:
            box.put_rows(rows)
