"""The cost of a request, estimated before any work: memory and steps.

Every entry point that allocates or loops by a user's numbers (``simulate``,
``simulate_batch``, the chaos indicators, the control study) states its request as
a :class:`Cost` (bytes it will hold, steps or loop iterations it will take, computed
from the user's numbers with Python's integers and floats, which do not overflow)
and calls :meth:`Cost.check`, which refuses it in one line naming the parameter and
the estimate where it exceeds:

* :func:`memory_limit`: :data:`MEMORY_FRACTION` of the memory this process may use
  (:func:`available_memory`: the least of the physical memory, ``os.sysconf``, the
  cgroup v2 ``memory.max`` and the soft ``RLIMIT_AS``);
* :data:`MAX_STEPS`: steps of a request (a fixed-step run's t_end / dt, summed over
  trajectories, the iterations of an analysis's loop).

The limits refuse what cannot end or cannot fit, before numpy tries to allocate it
(a MemoryError after gigabytes, or an allocation of hundreds of GiB).
"""

from __future__ import annotations

import math
import os
from dataclasses import dataclass

try:
    import resource
except ImportError:  # pragma: no cover - Windows
    resource = None  # type: ignore[assignment]

from spatial_pendulum.integrate.errors import SolverError

#: The fraction of physical memory one request may hold.
MEMORY_FRACTION = 0.5
#: Most steps of one request: a fixed-step run's t_end / dt, summed over trajectories,
#: or the iterations of an analysis's loop (at ~100 ns a step, years).
MAX_STEPS = 10**15
#: Bytes of one float64.
FLOAT = 8
#: Assumed where the system does not say (os.sysconf unavailable).
_FALLBACK_MEMORY = 8 * 10**9
#: This process's cgroup v2 memory limit ("max" where there is none).
CGROUP_MEMORY_MAX = "/sys/fs/cgroup/memory.max"


def physical_memory() -> int:
    """This machine's physical memory [bytes] (``os.sysconf``; 8 GB where unknown)."""
    try:
        pages, size = os.sysconf("SC_PHYS_PAGES"), os.sysconf("SC_PAGE_SIZE")
    except (ValueError, OSError, AttributeError):
        return _FALLBACK_MEMORY
    return pages * size if pages > 0 and size > 0 else _FALLBACK_MEMORY


def cgroup_memory(path: str = CGROUP_MEMORY_MAX) -> int | None:
    """The cgroup v2 memory limit [bytes] of this process, None where there is none
    (no such file, ``"max"``, or not a number); the file is read bounded (64 bytes:
    it holds one number)."""
    try:
        with open(path, "rb") as f:
            text = f.read(64)
    except OSError:
        return None
    try:
        value = int(text.strip())
    except ValueError:
        return None
    return value if value > 0 else None


def address_space_limit() -> int | None:
    """The soft ``RLIMIT_AS`` [bytes] of this process, None where it is unlimited."""
    if resource is None:  # pragma: no cover - Windows
        return None
    try:
        soft, _ = resource.getrlimit(resource.RLIMIT_AS)
    except (ValueError, OSError):  # pragma: no cover
        return None
    return soft if soft != resource.RLIM_INFINITY and soft > 0 else None


def available_memory() -> tuple[int, str]:
    """The memory this process may use [bytes] and where the bound comes from: the
    least of the physical memory, the cgroup v2 ``memory.max`` and the soft
    ``RLIMIT_AS``."""
    found = [(physical_memory(), "physical")]
    cgroup = cgroup_memory()
    if cgroup is not None:
        found.append((cgroup, "cgroup"))
    rlimit = address_space_limit()
    if rlimit is not None:
        found.append((rlimit, "RLIMIT_AS"))
    return min(found, key=lambda f: f[0])


def memory_limit() -> int:
    """The bytes one request may hold: :data:`MEMORY_FRACTION` of
    :func:`available_memory`."""
    return int(available_memory()[0] * MEMORY_FRACTION)


def _whose() -> str:
    """Where the default limit comes from, in words: ``" (0.5 of this machine's 8 GB
    of memory)"``."""
    nbytes, source = available_memory()
    if source == "physical":
        return f" ({MEMORY_FRACTION:g} of this machine's {size(nbytes)} of memory)"
    where = "its cgroup's memory.max" if source == "cgroup" else "its RLIMIT_AS"
    return f" ({MEMORY_FRACTION:g} of the {size(nbytes)} of memory this process may use: {where})"


def size(nbytes: float) -> str:
    """``nbytes`` in decimal units: ``"4.8 TB"``."""
    for unit, scale in (("EB", 1e18), ("PB", 1e15), ("TB", 1e12), ("GB", 1e9), ("MB", 1e6),
                        ("kB", 1e3)):
        if nbytes >= scale:
            return f"{nbytes / scale:.3g} {unit}"
    return f"{nbytes:.3g} bytes"


def intervals(ratio: float) -> int | float:
    """The number of intervals ``round(ratio)`` (at least 1) of a ratio of the user's
    numbers (``t_total / output_dt``): an int, or the float itself beyond 2**62 (a
    count no loop reaches, kept a float so the estimate needs no huge integer and
    never overflows); a ratio that is NaN or negative is refused in one line."""
    if not ratio >= 0:
        raise SolverError(f"the number of intervals must be a number >= 0, got {ratio!r}")
    return max(1, round(ratio)) if ratio < 2.0**62 else ratio


@dataclass(frozen=True)
class Cost:
    """The memory and steps of a request, and what to say if they are too many.

    ``what``: who asks (``"simulate_batch"``); ``parameter``: what the user lowers or
    raises to fix it (``"the number of trajectories or output_dt"``); ``detail``: the
    estimate's terms in words (``"1e+08 trajectories x 1001 samples x 6 values"``).
    ``nbytes`` and ``steps`` may be floats (inf) where the user's numbers are huge.
    """

    what: str
    parameter: str
    detail: str
    nbytes: int | float = 0
    steps: int | float = 0

    def check(self, memory: int | None = None, steps: int | float | None = None) -> Cost:
        """Return the cost if it is within the limits (default :func:`memory_limit`
        and :data:`MAX_STEPS`), else raise :class:`SolverError` in one line: an
        estimate that is NaN or negative (a bug in its terms) is refused too, and so is
        an infinite one (more than any limit)."""
        mem = memory_limit() if memory is None else memory
        most = MAX_STEPS if steps is None else steps
        for value, unit in ((self.nbytes, "bytes"), (self.steps, "steps")):
            if not value >= 0:  # NaN or negative: no estimate at all
                raise SolverError(f"{self.what}: {self.detail} have no estimate of their "
                                  f"{unit} (got {value!r}): change {self.parameter}")
        if not self.nbytes <= mem:
            whose = _whose() if memory is None else ""
            shown = size(self.nbytes) if math.isfinite(self.nbytes) else "more than any machine has"
            raise SolverError(
                f"{self.what}: {self.detail} need {shown}; the limit is {size(mem)}{whose}: "
                f"change {self.parameter}")
        if not self.steps <= most:
            shown = f"{self.steps:.3g}" if math.isfinite(self.steps) else "more than 1e+308"
            raise SolverError(
                f"{self.what}: {self.detail} take {shown} steps; the limit is {most:.3g} "
                f"steps: change {self.parameter}")
        return self
