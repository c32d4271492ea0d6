"""Types of command-line arguments: each refuses a bad value with one line naming
the value and what is allowed (argparse adds the argument's name)."""

from __future__ import annotations

import argparse
import math

MAX_IMAGE_SIZE = 16384  # = symgen.tracing.camera.MAX_IMAGE_SIZE


def _number(text: str) -> float:
    try:
        v = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"must be a number, got {text!r}") from None
    if not math.isfinite(v):
        raise argparse.ArgumentTypeError(f"must be a finite number, got {text!r}")
    return v


def positive_float(text: str) -> float:
    """A finite number > 0 (a step size, a tolerance, a timeout)."""
    v = _number(text)
    if not v > 0:
        raise argparse.ArgumentTypeError(f"must be a finite number > 0, got {text!r}")
    return v


def finite_float(text: str) -> float:
    return _number(text)


def int_range(lo: int, hi: int | None = None):
    """An integer from lo to hi (inclusive; no upper bound with hi None)."""
    allowed = f"an integer from {lo} to {hi}" if hi is not None else f"an integer >= {lo}"

    def parse(text: str) -> int:
        try:
            v = int(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"must be {allowed}, got {text!r}") from None
        if v < lo or (hi is not None and v > hi):
            raise argparse.ArgumentTypeError(f"must be {allowed}, got {text!r}")
        return v

    parse.__name__ = allowed
    return parse


def image_size(text: str) -> tuple[int, int]:
    """WIDTHxHEIGHT, each from 1 to MAX_IMAGE_SIZE."""
    allowed = f"WIDTHxHEIGHT with each from 1 to {MAX_IMAGE_SIZE} (e.g. 400x300)"
    try:
        w, h = (int(v) for v in text.lower().split("x"))
    except ValueError:
        raise argparse.ArgumentTypeError(f"must be {allowed}, got {text!r}") from None
    if not (1 <= w <= MAX_IMAGE_SIZE and 1 <= h <= MAX_IMAGE_SIZE):
        raise argparse.ArgumentTypeError(f"must be {allowed}, got {text!r}")
    return w, h


class OneLineParser(argparse.ArgumentParser):
    """argparse, but a bad argument is one line on stderr (exit code 2), without the
    usage block: 'symgen render: error: argument --size: must be ..., got 'x''."""

    def error(self, message):
        self.exit(2, f"{self.prog}: error: {message} (see {self.prog} --help)\n")


def threads_arg(text: str) -> int:
    """A thread count from 1 to symgen.runtime.checks.thread_limit()."""
    from symgen.runtime.checks import thread_limit

    return int_range(1, thread_limit())(text)
