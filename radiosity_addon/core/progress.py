"""Progress reporting and cancellation shared by all bake stages."""
from .errors import Cancelled


class Progress:
    """Maps a stage's own 0..1 fraction into [start, end] of the whole bake.

    callback(fraction, message) may return False to cancel; the stage then raises Cancelled.
    """

    def __init__(self, callback=None, start=0.0, end=1.0):
        self.callback = callback
        self.start = start
        self.end = end

    def __call__(self, fraction, message):
        if self.callback is None:
            return
        f = self.start + (self.end - self.start) * min(max(float(fraction), 0.0), 1.0)
        if self.callback(f, message) is False:
            raise Cancelled(f"bake cancelled during: {message}")

    def sub(self, start, end):
        """A Progress for a sub-stage spanning [start, end] of this one."""
        span = self.end - self.start
        return Progress(self.callback, self.start + span * start, self.start + span * end)
