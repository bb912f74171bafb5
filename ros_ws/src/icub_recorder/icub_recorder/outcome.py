"""Which command a recording is about and how it ended, from /grounding/status. Pure.

The grounding node publishes one JSON status per state change (docs/live_graph.md):
accepted / executing / done / rejected, each with the command text as received. A command
is final at `done` or `rejected`; its outcome goes into the file's metadata.
"""
from __future__ import annotations

import json
from dataclasses import dataclass, field

FINAL_STATES = ('done', 'rejected', 'aborted')
OUTCOME_FIELDS = ('nearest_action', 'dtw_to_nearest', 'words_out', 'reason', 'grip', 'words')


@dataclass
class CommandOutcome:
    command: str
    state: str = 'accepted'
    fields: dict = field(default_factory=dict)

    @property
    def final(self) -> bool:
        return self.state in FINAL_STATES

    def metadata(self) -> dict[str, str]:
        """The file's `episode` metadata: strings only, as MCAP metadata is."""
        out = {'command': self.command, 'outcome': self.state}
        for key in OUTCOME_FIELDS:
            if key in self.fields:
                out[key] = str(self.fields[key])
        return out


class OutcomeTracker:
    """Feed it status texts; `current` is the first command heard since the last reset."""

    def __init__(self):
        self.current: CommandOutcome | None = None

    def feed(self, text: str) -> CommandOutcome | None:
        """Returns the command's outcome when this status made it final, else None."""
        try:
            status = json.loads(text)
            state, command = status['state'], status['command']
        except (ValueError, KeyError, TypeError):
            return None  # not a status this tracker understands; the recording keeps it anyway
        if state == 'ready' or not command:
            return None
        if self.current is None:
            if state not in ('accepted', 'rejected'):
                return None  # the tail of a command that began before this file
            self.current = CommandOutcome(command)
        if command != self.current.command or self.current.final:
            return None  # another command rejected as busy, or late statuses of this one
        if state == 'rejected' and self.current.state != 'rejected' and str(
                status.get('reason', '')).startswith('busy'):
            return None  # the same text said again while this one executes
        self.current.state = state
        self.current.fields.update({k: v for k, v in status.items() if k in OUTCOME_FIELDS})
        return self.current if self.current.final else None

    def reset(self) -> None:
        self.current = None
