"""Authenticated device datagrams: an HMAC over each one, and a window on its sequence.

Off loopback the session has a key (the control token, printed at start or read from a file
that only its owner can read). A network device then sends each datagram as its JSON message,
a newline, and the hex HMAC-SHA256 of the message under that key::

    {"type":"device","epoch":1734240000000000000,"seq":12,"pos":[0.01,-0.02,0.0]}
    3f1c...64 hex digits

so the key never travels and one observed datagram gives nothing to forge the next with. The
tag is compared in constant time (:func:`hmac.compare_digest`).

Each accepted datagram's ``(epoch, seq)`` must follow the last accepted one
(:class:`SequenceWindow`): within an epoch, ``seq`` must grow by 1 to :data:`SEQ_WINDOW`; a
device that restarts starts a new, higher ``epoch`` (its clock in ns), an explicit reset that
the HMAC authenticates. So a replayed datagram (an old ``seq``, or an old epoch after a
reset) is refused, and one datagram with a huge ``seq`` cannot lock out the genuine stream.
"""

from __future__ import annotations

import hashlib
import hmac
from pathlib import Path

from bimanual.errors import InputError
from bimanual.teleop.messages import MessageDropped

#: The shortest key accepted [characters]: 16 characters of a URL-safe token are 96 bits.
MIN_KEY_CHARS = 16
#: Largest step of ``seq`` between two accepted datagrams of an epoch: 100 s at 1 kHz of
#: lost datagrams; a bigger jump is refused (``out_of_window``).
SEQ_WINDOW = 100_000
#: Characters of the hex tag (SHA-256).
TAG_CHARS = 64


def check_key(key: str, where: str = "--token") -> str:
    """Refuse an empty or short key (one line, naming ``where``); return it."""
    if len(key) < MIN_KEY_CHARS:
        raise InputError(
            f"{where}: a token of {len(key)} characters is too short to protect control; "
            f"give at least {MIN_KEY_CHARS} (or none, to have one generated)"
        )
    return key


def read_key_file(path: str | Path) -> str:
    """The key in the file at ``path`` (first line), which only its owner may read."""
    p = Path(path)
    try:
        mode = p.stat().st_mode
        text = p.read_text(encoding="utf-8")
    except (OSError, UnicodeDecodeError) as exc:
        raise InputError(f"--token-file {p}: cannot read: {exc}") from None
    if mode & 0o077:
        raise InputError(
            f"--token-file {p}: readable by others (mode {mode & 0o777:o}); chmod 600 it"
        )
    return check_key(text.strip(), f"--token-file {p}")


def tag(key: str, message: bytes) -> bytes:
    """The hex HMAC-SHA256 of ``message`` under ``key``."""
    return hmac.new(key.encode(), message, hashlib.sha256).hexdigest().encode()


def sign(key: str, message: bytes) -> bytes:
    """The datagram carrying ``message`` and its tag."""
    return message + b"\n" + tag(key, message)


def verify(key: str | None, datagram: bytes) -> bytes:
    """The message of an authentic ``datagram`` (all of it when there is no key).

    Raises
    ------
    MessageDropped
        ``unauthorized``: no tag, or not the message's tag under ``key``.
    """
    if key is None:
        return datagram
    message, sep, given = datagram.rpartition(b"\n")
    if not sep or len(given) != TAG_CHARS:
        raise MessageDropped("unauthorized", "no HMAC tag")
    if not hmac.compare_digest(given, tag(key, message)):
        raise MessageDropped("unauthorized", "wrong HMAC tag")
    return message


class SequenceWindow:
    """The last accepted ``(epoch, seq)`` of a device, and what may follow it."""

    def __init__(self, window: int = SEQ_WINDOW) -> None:
        self.window = window
        self.last: tuple[int, int] | None = None

    def check(self, epoch: int, seq: int) -> bool:
        """Accept ``(epoch, seq)`` as the new last one, or raise :class:`MessageDropped`.

        Returns True when it starts a new epoch after an earlier one (a reset).
        ``replayed``: not after the last accepted one (an old epoch, or an old or repeated
        ``seq``); ``out_of_window``: ``seq`` more than :attr:`window` ahead in its epoch.
        """
        reset = self.last is not None and epoch > self.last[0]
        if self.last is not None:
            last_epoch, last_seq = self.last
            if epoch < last_epoch or (epoch == last_epoch and seq <= last_seq):
                raise MessageDropped("replayed", f"({epoch}, {seq}) is not after {self.last}")
            if epoch == last_epoch and seq - last_seq > self.window:
                raise MessageDropped("out_of_window", f"seq jumps {seq - last_seq} ahead")
        # The first datagram is taken whatever its seq: a device may have streamed for long
        # before this session started (with a key, it is authentic anyway).
        self.last = (epoch, seq)
        return reset


def epoch_of(obj: dict[str, object]) -> int:
    """The message's ``epoch`` (0 when absent), or raise :class:`MessageDropped`."""
    value = obj.get("epoch", 0)
    if not isinstance(value, int) or isinstance(value, bool) or value < 0:
        raise MessageDropped("malformed", "epoch must be a non-negative integer")
    return value
