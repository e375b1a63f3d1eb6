"""Safety between a live device and the simulation: workspace check, speed limit, watchdog.

Each piece is a small unit with plain inputs so that it can be tested by itself:

- :class:`SafetyConfig` holds every limit, with its unit;
- :func:`check_workspace` refuses a position outside the device's box;
- :class:`RateLimiter` caps the speed of the command the leader sees;
- :class:`Watchdog` says when the last command is too old to be trusted;
- :class:`DropCounter` counts the messages dropped, by reason.
"""

from __future__ import annotations

import math
import threading
from collections import Counter
from dataclasses import dataclass

Vec3 = tuple[float, float, float]


@dataclass(frozen=True)
class SafetyConfig:
    r"""Limits applied to every live command.

    Attributes
    ----------
    timeout_s : float
        A command older than this [s] makes the leader hold and flags ``input_lost``.
        Default 0.1 s: a haptic device streams at 1 kHz, so 100 missed periods is a lost link,
        not jitter (issue #7).
    max_speed_m_s : float
        Speed limit [m/s] of the filtered command in the device frame. Default 0.5 m/s: a
        fast deliberate hand motion across the Falcon's +-5 cm box takes ~0.2 s; a jump
        faster than this is a glitch or a teleport, and is ramped instead of followed.
    workspace_half_m : float
        Half-width [m] of the device's workspace box per axis, centred on the origin.
        Default 0.06 m: the Falcon's workspace is about +-5 cm per axis (docs/sources.md,
        'Haptic device'), plus 1 cm so a device pressed against its end stop is not refused.
    catch_up : float
        :math:`\kappa` of :class:`StreamPlayout`: a backlog of the device's samples (a
        stalled sender's burst) is played at :math:`1 + \kappa` device periods a tick.
        Default 1 (twice the device's own speed): the leader's target never steps more
        than twice the device's own move in a period, and a backlog of :math:`b` periods
        is caught up in :math:`b / \kappa` ticks (49 ms for the 49-period bursts of the
        reference client on a loaded machine, docs/operators.md).
    """

    timeout_s: float = 0.1
    max_speed_m_s: float = 0.5
    workspace_half_m: float = 0.06
    catch_up: float = 1.0

    def __post_init__(self) -> None:
        for name in ("timeout_s", "max_speed_m_s", "workspace_half_m"):
            value = getattr(self, name)
            if not (math.isfinite(value) and value > 0):
                from bimanual.errors import InputError

                raise InputError(f"safety limit {name} must be a positive number, got {value}")
        if not (math.isfinite(self.catch_up) and self.catch_up >= 0):
            from bimanual.errors import InputError

            raise InputError(f"safety catch_up must be >= 0, got {self.catch_up}")


def check_workspace(position: Vec3, half_m: float) -> bool:
    """Return True when every coordinate satisfies ``|p_i| <= half_m`` (and is finite)."""
    return all(math.isfinite(p) and abs(p) <= half_m for p in position)


class RateLimiter:
    """Move the output toward the target by at most ``v_max dt`` per period.

    .. math:: u_{k+1} = u_k + \\mathrm{clip}_{\\|\\cdot\\| \\le v_{max} n \\Delta t}(r - u_k)

    The step is clipped along the displacement's direction (its Euclidean norm), so a jump is
    followed in a straight line at the limit speed.

    Parameters
    ----------
    max_speed_m_s : float
        Speed limit [m/s].
    dt : float
        Control period [s].
    """

    def __init__(self, max_speed_m_s: float, dt: float) -> None:
        self._max_step = max_speed_m_s * dt
        self._output: Vec3 | None = None
        self.limited_ticks = 0

    @property
    def output(self) -> Vec3 | None:
        """The last filtered command, None before the first one."""
        return self._output

    def reset(self, position: Vec3 | None = None) -> None:
        """Forget the history; the next target (or ``position``) is taken as is."""
        self._output = position

    def update(self, target: Vec3, n_ticks: int = 1) -> Vec3:
        """Return the filtered command after ``n_ticks`` periods toward ``target``."""
        if self._output is None:
            self._output = target
            return target
        d = (target[0] - self._output[0], target[1] - self._output[1], target[2] - self._output[2])
        dist = math.sqrt(d[0] * d[0] + d[1] * d[1] + d[2] * d[2])
        max_step = self._max_step * n_ticks
        if dist <= max_step * (1.0 + 1e-9):  # land exactly on the target, despite rounding
            self._output = target
        else:
            s = max_step / dist
            o = self._output
            self._output = (o[0] + s * d[0], o[1] + s * d[1], o[2] + s * d[2])
            self.limited_ticks += n_ticks
        return self._output


class StreamPlayout:
    r"""Play the device's stream one device period a tick: a burst is spread, not jumped.

    ``seq`` counts the device's periods (a network device's samples, one per control
    period). A sender that stalls and then sends its backlog at once makes the newest
    command jump :math:`b` periods' move in one tick; taken as it comes, the rate limiter
    let 0.5 mm of it through a tick (0.042 mm at the trace's fastest) and the ball fell.
    Instead the played point :math:`(s_k, u_k)` advances towards the newest command
    :math:`(s, r)` by at most :math:`(1 + \kappa) n` periods in a tick of :math:`n`:

    .. math:: a = \min(s - s_k, (1 + \kappa) n), \quad
              u_{k+1} = u_k + \frac{a}{s - s_k} (r - u_k), \quad s_{k+1} = s_k + a

    so a burst of :math:`b` periods reaches the leader in equal steps of
    :math:`(1 + \kappa) / b` of its move (the last one the rest), each at most
    :math:`1 + \kappa` times the device's own mean move a period over the burst. The added
    latency: a backlog of :math:`b` periods is caught up in :math:`\lceil b / \kappa \rceil`
    ticks, while it lags by what is left of it; a device on time (:math:`s - s_k \le n`) is
    followed at once, as before. A ``seq`` below the played point (a restarted device) or
    the first command is taken as is. The lag is bounded: a backlog of more than
    ``max_backlog`` periods (the watchdog's timeout: older input would count as lost) is not
    played out but taken as is, the rate limiter after it bounding the step; so a device
    whose ``seq`` runs faster than :math:`1 + \kappa` a control period cannot fall ever
    further behind.
    """

    def __init__(self, catch_up: float, max_backlog: float) -> None:
        self.rate = 1.0 + catch_up
        self.max_backlog = max_backlog
        self._seq = 0.0
        self._output: Vec3 | None = None
        self._caught_up = True

    @property
    def caught_up(self) -> bool:
        """The played point is the newest command (no backlog left)."""
        return self._caught_up

    def reset(self) -> None:
        """Forget the stream; the next command is taken as is."""
        self._output = None
        self._caught_up = True

    def update(self, seq: int, target: Vec3, n_ticks: int = 1) -> Vec3:
        """The device position to command after ``n_ticks`` periods of the stream whose
        newest sample is ``target`` (``seq``)."""
        backlog = seq - self._seq
        step = self.rate * n_ticks
        # the first command, a restarted device, a backlog past the bound, or one caught up
        # in this tick: the newest command as is
        if self._output is None or not 0 <= backlog <= self.max_backlog or step >= backlog:
            self._seq, self._output, self._caught_up = float(seq), target, True
            return target
        f, o = step / backlog, self._output
        out = (
            o[0] + f * (target[0] - o[0]),
            o[1] + f * (target[1] - o[1]),
            o[2] + f * (target[2] - o[2]),
        )
        self._seq, self._output, self._caught_up = self._seq + step, out, False
        return out


class Watchdog:
    """Tell whether the last command is fresh, and when the link was lost.

    Parameters
    ----------
    timeout_s : float
        Age [s] beyond which a command is stale.
    """

    def __init__(self, timeout_s: float) -> None:
        self.timeout_s = timeout_s
        self.lost = False
        self.episodes = 0

    def check(self, command_age_s: float | None) -> bool:
        """Return True when the command may drive the leader.

        ``command_age_s`` is None when no command has arrived since the start: the leader
        waits, but nothing was lost. The first stale check after a fresh one opens a new lost
        episode (``episodes`` + 1).
        """
        if command_age_s is None:
            return False
        fresh = command_age_s <= self.timeout_s
        if not fresh and not self.lost:
            self.lost = True
            self.episodes += 1
        elif fresh:
            self.lost = False
        return fresh

    def reset(self) -> None:
        """Forget the current episode (a new session starts with nothing lost)."""
        self.lost = False


class DropCounter:
    """Thread-safe count of dropped messages by reason (``malformed``, ``out_of_range``...)."""

    def __init__(self) -> None:
        self._lock = threading.Lock()
        self._counts: Counter[str] = Counter()

    def add(self, reason: str) -> None:
        """Count one dropped message."""
        with self._lock:
            self._counts[reason] += 1

    def replace(self, counts: dict[str, int]) -> None:
        """Make the counts ``counts`` (another process's counter, copied in)."""
        with self._lock:
            self._counts = Counter(counts)

    def plus(self, other: dict[str, int]) -> dict[str, int]:
        """This counter's own counts plus ``other`` (another process's), by reason."""
        with self._lock:
            total = self._counts.copy()
        total.update(other)
        return dict(total)

    def as_dict(self) -> dict[str, int]:
        """Return a copy of the counts."""
        with self._lock:
            return dict(self._counts)

    @property
    def total(self) -> int:
        """All dropped messages."""
        with self._lock:
            return sum(self._counts.values())
