"""The entry-point form every SpiRob node shares, with clean stops on SIGINT and SIGTERM.

A node whose constructor rejects its parameters (a bad value, a missing file, a checkpoint
that does not load) prints one clear line and exits with code 2 instead of a traceback; a
running node spins until SIGINT, SIGTERM or an external shutdown and then exits with code 0.

Why not `rclpy.spin` with rclpy's own signal handlers: on SIGINT they shut the context down at
once, while the executor may be inside a callback (`take_message` then fails with "Unable to
convert call argument") and worker threads may be publishing ("publisher's context is
invalid"), and SIGTERM killed the process without cleanup. Here rclpy's handlers are off, the
first signal only sets a flag, the loop ends between callbacks, and then, in this order: the
node's `cleanup` (worker threads joined while the context is still valid), destroy_node,
rclpy shutdown. A second signal during a slow cleanup (the recorder's drain) cuts the
cleanup short with KeyboardInterrupt, which spin_node catches: the node is still destroyed.
Node modules call `stop_early` before their heavy imports (torch, MuJoCo: seconds), so a stop
during start-up is also clean; only the interpreter's own first ~0.3 s remain Python's default.
"""
from __future__ import annotations

import signal
import sys
import threading
from pathlib import Path
from typing import Any, Callable, TypeVar

NodeT = TypeVar("NodeT")

#: What a constructor raises for bad configuration (ParameterException is added at run time).
CONFIG_ERRORS: tuple[type[BaseException], ...] = (ValueError, TypeError, KeyError, OSError)
#: How often the spin loop looks at the stop flag (s): the latency of a stop.
POLL_S = 0.1


class StopRequest:
    """SIGINT/SIGTERM -> a flag (installed for the lifetime of the node process)."""

    def __init__(self) -> None:
        self.event = threading.Event()
        self.signum: int | None = None
        for signum in (signal.SIGINT, signal.SIGTERM):
            signal.signal(signum, self._handle)

    def _handle(self, signum: int, frame: Any) -> None:
        if self.event.is_set():  # a second signal: stop waiting for the cleanup
            raise KeyboardInterrupt
        self.signum = signum
        self.event.set()

    def is_set(self) -> bool:
        return self.event.is_set()


_EARLY: StopRequest | None = None


def stop_early(module_name: str, executable: str) -> None:
    """Take SIGINT/SIGTERM from now on if this process runs the node (`python -m` the module, or
    its console script `executable`): called at the top of a node module, before its heavy
    imports. A no-op when the module is merely imported (tests, other programs)."""
    global _EARLY
    if _EARLY is None and (module_name == "__main__" or Path(sys.argv[0]).stem == executable):
        _EARLY = StopRequest()


def ignore_late_signals() -> None:
    """Once a node has stopped and only the interpreter's exit is left: ignore SIGINT/SIGTERM.
    Python restores the default handlers while it finalises (seconds with torch loaded), and a
    signal then would end an already clean exit with -2/-15 instead of its code."""
    for signum in (signal.SIGINT, signal.SIGTERM):
        signal.signal(signum, signal.SIG_IGN)


def init(args=None) -> StopRequest:
    """rclpy.init without rclpy's signal handlers, ours installed instead (or stop_early's)."""
    import rclpy
    from rclpy.signals import SignalHandlerOptions

    stop = _EARLY or StopRequest()
    rclpy.init(args=args, signal_handler_options=SignalHandlerOptions.NO)
    return stop


def build_node(name: str, factory: Callable[[], NodeT]) -> NodeT | None:
    """Build a node (rclpy already initialised); on bad configuration print one line, shut
    rclpy down and return None, so the caller exits with code 2."""
    import rclpy
    from rclpy.exceptions import ParameterException

    try:
        return factory()
    except (*CONFIG_ERRORS, ParameterException) as err:
        message = err.args[0] if isinstance(err, KeyError) and err.args else err
        print(f"{name}: {message}", file=sys.stderr)
        rclpy.try_shutdown()
        return None


def spin_until_stopped(executor: Any, stop: StopRequest, done: Callable[[], bool] | None = None) -> None:
    """Spin between callbacks until a signal, an external shutdown or `done()`."""
    import rclpy
    from rclpy.executors import ExternalShutdownException

    try:
        while not stop.is_set() and rclpy.ok(context=executor.context) and not (done is not None and done()):
            executor.spin_once(timeout_sec=POLL_S)
    except ExternalShutdownException:
        pass


def spin_node(name: str, factory: Callable[[], NodeT], args=None,
              cleanup: Callable[[NodeT, Any], int | None] | None = None,
              start: Callable[[NodeT], bool] | None = None) -> int:
    """Init rclpy, build the node with ``factory``, run ``start(node)`` (False -> exit 2, e.g. a
    lifecycle node whose autostart configure failed), spin it until stopped; then
    ``cleanup(node, executor)`` (it may still spin the executor; a returned int is the exit
    code) and destroy_node. 0 on a clean stop."""
    import rclpy
    from rclpy.executors import SingleThreadedExecutor

    stop = init(args)
    node = build_node(name, factory)
    if node is None:
        return 2
    executor = SingleThreadedExecutor()
    executor.add_node(node)
    code = 0
    try:
        if start is not None and not start(node):
            code = 2
        else:
            spin_until_stopped(executor, stop)
    finally:
        try:
            if cleanup is not None and (result := cleanup(node, executor)) is not None:
                code = result
        except KeyboardInterrupt:  # a second signal: the cleanup was cut short
            pass
        executor.remove_node(node)
        node.destroy_node()  # nodes join their own threads here before the context goes
        executor.shutdown(timeout_sec=1.0)
        rclpy.try_shutdown()
        ignore_late_signals()
    return code


__all__ = ["CONFIG_ERRORS", "POLL_S", "StopRequest", "stop_early", "init", "build_node", "spin_until_stopped",
           "spin_node", "ignore_late_signals"]
