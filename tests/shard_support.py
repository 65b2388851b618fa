"""Test support for out-of-core problems: real shards that raise Ctrl-C's flag mid-pass."""

from __future__ import annotations

from camplan import interrupt
from camplan.problems.columns import Block, ShardColumns


class StopsAfter(ShardColumns):
    """Real shards, read from disk every time, that ask the process to stop (Ctrl-C's
    flag, `camplan.interrupt`) once ``reads`` blocks are read: a stop arriving in the middle
    of a streamed pass."""

    def __init__(self, sharded, reads: int) -> None:
        super().__init__(sharded, cache_mb=0)
        self.left = reads

    def read(self, index: int) -> Block:
        self.left -= 1
        if self.left == 0:
            interrupt.request()
        return super().read(index)
