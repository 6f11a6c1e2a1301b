"""A machine-wide pool of model slots, shared by every yade run that `make study` starts.

`make study` starts its experiments side by side (the specimen seeds, the resistance push, the two
track sweeps, the closed loop of each experiment), each as its own process tree (lib.batch.sweep ->
yade-batch -> yade, calibration.loop -> yade), so that no core idles while one experiment's last
run finishes. Each yade run takes one of N slots before it builds its model and holds it until the
process ends: at most N models step at once, however many runs are waiting.

The pool is named by the environment:

* ``STUDY_SLOTS=DIR:N``: the pool's folder and its number of slots (make study sets it; unset, a run
  goes at once, as when a script is run by hand or by the tests);
* ``STUDY_SLOT_PRIORITY=P`` (default 5): a free slot goes to the waiting run with the lowest P, the
  earliest first among equals. make study gives the longest chains of dependent runs (the resistance
  and its loop) the lowest P, so that they do not end the study alone;
* ``STUDY_SLOT_GRACE_S`` (default GRACE_S): how long a slot freed by a more urgent run is kept for
  that run's successor.

A slot is an ``flock``-ed file (``DIR/slot-<i>.lock``): the kernel releases it when the process ends,
however it ends. The waiting order is kept by ticket files (``DIR/waiting/<P>-<time>-<pid>``); a
ticket whose process is gone is removed by the next waiter. The order is a preference, the bound is
strict: only the first waiter tries the slots, and flock arbitrates. A slot freed by a more urgent run
is left to that run's chain for GRACE_S (its next run is a few seconds away) before a less urgent
waiter may take it: each slot file holds the priority of its last holder.

Pure Python (no yade), so that it is tested without YADE (tests/test_slots.py).
"""
import fcntl
import os
import sys
import time

ENV_POOL = "STUDY_SLOTS"
ENV_PRIORITY = "STUDY_SLOT_PRIORITY"
ENV_GRACE = "STUDY_SLOT_GRACE_S"
DEFAULT_PRIORITY = 5
# A slot freed by a run is kept this long (s) from less urgent waiters: the next run of the same chain (a
# step's successor, the loop's next rerun) reaches the pool 5-15 s after its predecessor ends (make, python
# and yade start-up), and without the wait a long run of a lesser chain would take the slot for minutes.
GRACE_S = 20.0

_held = None  # the slot this process holds: (file object, index)


class SlotError(ValueError):
    """A malformed pool or priority setting."""


def parse_pool(spec):
    """``DIR:N`` -> (DIR, N) with N >= 1; a clear error naming STUDY_SLOTS otherwise."""
    folder, sep, count = str(spec).rpartition(":")
    if not sep or not folder:
        raise SlotError(f"{ENV_POOL}={spec!r}: expected DIR:N (a folder and a number of slots)")
    try:
        n = int(count)
    except ValueError:
        raise SlotError(f"{ENV_POOL}={spec!r}: the number of slots {count!r} is not an integer") from None
    if n < 1:
        raise SlotError(f"{ENV_POOL}={spec!r}: the number of slots must be >= 1, got {n}")
    return folder, n


def parse_priority(text):
    try:
        value = int(text)
    except (TypeError, ValueError):
        raise SlotError(f"{ENV_PRIORITY}={text!r}: expected an integer >= 0") from None
    if value < 0:
        raise SlotError(f"{ENV_PRIORITY}={text!r}: expected an integer >= 0")
    return value


def _started_after(pid, stamp_ns):
    """Did process ``pid`` start after the time ``stamp_ns`` (its ticket is then another's, pid reused)?"""
    try:
        with open(f"/proc/{pid}/stat") as stream:
            ticks = int(stream.read().rsplit(")", 1)[1].split()[19])
        with open("/proc/stat") as stream:
            boot = next(int(line.split()[1]) for line in stream if line.startswith("btime "))
    except (OSError, ValueError, IndexError, StopIteration):
        return False
    return boot + ticks / os.sysconf("SC_CLK_TCK") > stamp_ns * 1e-9 + 2.0


def _alive(pid, stamp_ns=None):
    """Is the ticket's process still there (and the same process, not a later one with its pid)?"""
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except PermissionError:
        pass
    return stamp_ns is None or not _started_after(pid, stamp_ns)


def _queue(waiting):
    """The live tickets, first in line first; tickets of ended processes are removed."""
    tickets = []
    for name in os.listdir(waiting):
        try:
            priority, stamp, pid = name.split("-")
            key = (int(priority), int(stamp), int(pid))
        except ValueError:
            continue
        if not _alive(key[2], key[1]):
            try:
                os.unlink(os.path.join(waiting, name))
            except FileNotFoundError:
                pass
            continue
        tickets.append((key, name))
    return [name for _, name in sorted(tickets)]


def _last_holder(stream):
    """(priority, the file's text) of the slot's last holder; priority None if it had none."""
    stream.seek(0)
    text = stream.read()
    try:
        return int(text.split()[0]), text
    except (IndexError, ValueError):
        return None, text


def _try_slots(folder, n, priority, free_since, grace_s):
    """A free slot, locked, or None. A slot last held by a more urgent run (lower priority number) is left
    to it for ``grace_s`` after this waiter first found it free: that run's successor (the next run of
    the same chain, which starts a few seconds after it) takes it if it comes."""
    now = time.time()
    for i in range(n):
        stream = open(os.path.join(folder, f"slot-{i}.lock"), "a+")
        try:
            fcntl.flock(stream, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except BlockingIOError:
            stream.close()
            continue
        last, text = _last_holder(stream)
        # the grace runs from when this waiter first saw the slot free after *this* holder (its pid in the text)
        if last is not None and last < priority and now - free_since.setdefault((i, text), now) < grace_s:
            stream.close()  # releases the lock
            continue
        stream.truncate(0)
        stream.write(f"{int(priority)} {os.getpid()}\n")
        stream.flush()
        return stream, i
    return None


def acquire(folder, n, priority=DEFAULT_PRIORITY, label="run", poll_s=0.2, stream=sys.stderr, timeout_s=None,
            grace_s=None):
    """Wait for one of the ``n`` slots of the pool in ``folder``; return (file object, index).

    The slot is held while the file object is open (close it, or end the process, to free it).
    A line goes to ``stream`` when the run has to wait, and another when it gets its slot.
    ``timeout_s``: give up after this long (TimeoutError); None, wait as long as it takes.
    ``grace_s``: how long a slot freed by a more urgent run is kept for its successor (default GRACE_S).
    """
    grace_s = GRACE_S if grace_s is None else grace_s
    free_since = {}
    priority = parse_priority(priority)
    waiting = os.path.join(folder, "waiting")
    os.makedirs(waiting, exist_ok=True)
    ticket = f"{int(priority):04d}-{time.time_ns():020d}-{os.getpid()}"
    path = os.path.join(waiting, ticket)
    open(path, "w").close()
    start, told = time.time(), False
    try:
        while True:
            queue = _queue(waiting)
            if queue and queue[0] == ticket:
                got = _try_slots(folder, n, priority, free_since, grace_s)
                if got is not None:
                    if told and stream is not None:
                        print(f"slots: {label} got slot {got[1]} of {n} after {time.time() - start:.0f} s",
                              file=stream, flush=True)
                    return got
            if timeout_s is not None and time.time() - start > timeout_s:
                raise TimeoutError(f"slots: {label} got no slot of {n} in {folder} within {timeout_s} s")
            if not told and stream is not None:
                print(f"slots: {label} waits for one of {n} slots (priority {priority})", file=stream, flush=True)
                told = True
            time.sleep(poll_s)
    finally:
        try:
            os.unlink(path)
        except FileNotFoundError:
            pass


def hold(label, environ=None, stream=sys.stderr):
    """Take a slot of the pool that ``STUDY_SLOTS`` names and keep it until the process ends.

    No pool named: returns None at once. A second call in the same process keeps the slot it has.
    Returns the slot's index.
    """
    global _held
    environ = os.environ if environ is None else environ
    spec = environ.get(ENV_POOL)
    if not spec:
        return None
    if _held is not None:
        return _held[1]
    folder, n = parse_pool(spec)
    try:
        grace_s = float(environ.get(ENV_GRACE, GRACE_S))
    except ValueError:
        raise SlotError(f"{ENV_GRACE}={environ.get(ENV_GRACE)!r}: expected a number of seconds") from None
    _held = acquire(folder, n, environ.get(ENV_PRIORITY, DEFAULT_PRIORITY), label, stream=stream, grace_s=grace_s)
    return _held[1]


def main(argv=None):
    """``python3 -m lib.batch.slots LABEL -- COMMAND ...``: run COMMAND holding a slot (for tests and shells)."""
    import subprocess

    argv = list(sys.argv[1:] if argv is None else argv)
    if "--" not in argv or argv.index("--") != 1 or len(argv) < 3:
        raise SystemExit("usage: python3 -m lib.batch.slots LABEL -- COMMAND [ARG ...]")
    try:
        hold(argv[0])
    except SlotError as exc:
        raise SystemExit(f"slots: {exc}")
    return subprocess.call(argv[2:])


if __name__ == "__main__":
    sys.exit(main())
