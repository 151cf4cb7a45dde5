"""``CachedWaitSetExecutor``: rclpy's single-threaded executor without its per-wake-up rebuild.

On every wake-up, rclpy's ``SingleThreadedExecutor`` (Jazzy, rclpy 7.1) walks every entity of every node, asks
each callback group whether it may run, enters each handle through an ``ExitStack``, allocates a new wait set and
then searches the ready lists entity by entity; and every callback it runs triggers its guard condition, which
wakes it once more for nothing. A composed vehicle (bridge, delta and policy: their subscriptions, timers, the
parameter services of three nodes) has about 80 entities, so that bookkeeping is a large share of the work of
a lockstep step (docs/performance.md, "The executor").

This executor gathers the entities once into a plan and gathers them again only after a node created or
destroyed one (rclpy calls ``wake()`` on the node's executor then), or a node was added or removed. Each wait
reuses the plan's wait set and finds the ready entities by handle pointer. Its handles are entered (marked in use,
so rclpy defers their destruction) once for as long as ``spin()`` uses the plan, and per wait otherwise; a plan is
let go of only in the spinning thread, between waits, so nothing is destroyed while it is waited on. Callbacks run
in rclpy's order: waitables, timers, subscriptions, guard conditions, clients, services.

A plain (not ``async``) subscription or timer callback is called in place (:class:`_DirectCall`): the same take,
callback group and work-tracker calls as rclpy's handler, without its ``Task``, its coroutine and its two triggers
of the executor's guard condition, each of which woke the next wait for nothing (rclpy's wait set leaves out an
entity while its handler runs and the trigger adds it back; the plan's wait set never leaves one out). Every other
callback runs through rclpy's own handlers (``_make_handler`` and the ``_take_*`` methods).

What the plan does not cover goes to rclpy's implementation unchanged: a wait for a subset of nodes, a timeout
given as a ``TimeoutObject`` (``spin_until_future_complete``), and any task in progress (a coroutine callback, a
future's done callback, ``create_task``), which is also the only time a callback group can be busy in a
single-threaded executor. The plan assumes one executor per node, as rclpy does.
"""

from __future__ import annotations

import inspect
import time
from dataclasses import dataclass, field

from rclpy.exceptions import InvalidHandle
from rclpy.executors import ConditionReachedException, ExternalShutdownException, ShutdownException
from rclpy.executors import SingleThreadedExecutor, TimeoutException
from rclpy.impl.implementation_singleton import rclpy_implementation as _rclpy
from rclpy.subscription import Subscription
from rclpy.timer import Timer


@dataclass
class _Plan:
    """The entities of the executor's nodes, as the wait set takes them, and their lookup by handle pointer."""

    handles: list = field(default_factory=list)  # every handle entered during a wait (context last)
    subscriptions: dict = field(default_factory=dict)  # handle pointer -> (subscription, node)
    timers: dict = field(default_factory=dict)
    clients: dict = field(default_factory=dict)
    services: dict = field(default_factory=dict)
    node_guards: list = field(default_factory=list)  # (guard condition, node)
    guard_handles: list = field(default_factory=list)  # the nodes' and the executor's own
    waitables: list = field(default_factory=list)  # (waitable, node)
    wait_set: object = None
    changes: int = 0  # the executor's change count when the entities were gathered


class CachedWaitSetExecutor(SingleThreadedExecutor):
    """A ``SingleThreadedExecutor`` that rebuilds its wait set only when the set of entities changes."""

    def __init__(self, *, context=None) -> None:
        super().__init__(context=context)
        self._plan: _Plan | None = None  # None: gather again before the next wait
        self._changes = 0  # bumped on every change (from any thread); a plan is for the count it was gathered at
        self._held: _Plan | None = None  # the plan whose handles are entered until it is let go of
        self._spinning = False
        self.plans_built = 0  # how often the entities were gathered (tests, diagnostics)

    # any change of the nodes or their entities: gather again before the next wait
    def wake(self) -> None:
        self._changes += 1
        super().wake()

    def add_node(self, node) -> bool:
        self._changes += 1
        return super().add_node(node)

    def remove_node(self, node) -> None:
        self._changes += 1
        super().remove_node(node)

    def spin(self) -> None:
        self._spinning = True
        try:
            super().spin()
        finally:
            self._spinning = False
            self._let_go()

    def _let_go(self) -> None:
        """Leave the held plan's handles (spinning thread only): what was destroyed meanwhile is destroyed now."""
        held, self._held = self._held, None
        if held is not None:
            _leave(held.handles)

    def _current_plan(self) -> _Plan | None:
        """The plan for the next wait, its handles entered while spinning; None if one is gone (gather again)."""
        plan = self._plan
        if plan is not None and plan.changes != self._changes:
            plan = None  # a change since it was gathered (perhaps while it was being gathered)
        if plan is not None and (plan is self._held or not self._spinning):
            return plan
        self._let_go()
        plan = self._plan = plan or self._build_plan()
        if self._spinning:
            if not _enter(plan.handles):
                self._plan = None
                return None
            self._held = plan
        return plan

    def _build_plan(self) -> _Plan:
        plan = _Plan(changes=self._changes)
        counts = dict(subscriptions=0, guard_conditions=0, timers=0, clients=0, services=0, events=0)
        for node in self.get_nodes():
            for sub in node.subscriptions:
                plan.subscriptions[sub.handle.pointer] = (sub, node)
            for tmr in node.timers:
                plan.timers[tmr.handle.pointer] = (tmr, node)
            for cli in node.clients:
                plan.clients[cli.handle.pointer] = (cli, node)
            for srv in node.services:
                plan.services[srv.handle.pointer] = (srv, node)
            for gc in node.guards:
                plan.node_guards.append((gc, node))
            for wt in node.waitables:
                plan.waitables.append((wt, node))
                n = wt.get_num_entities()
                counts["subscriptions"] += n.num_subscriptions
                counts["guard_conditions"] += n.num_guard_conditions
                counts["timers"] += n.num_timers
                counts["clients"] += n.num_clients
                counts["services"] += n.num_services
                counts["events"] += n.num_events
        plan.guard_handles = [gc.handle for gc, _ in plan.node_guards] + [self._guard.handle, self._sigint_gc.handle]
        counts["subscriptions"] += len(plan.subscriptions)
        counts["timers"] += len(plan.timers)
        counts["clients"] += len(plan.clients)
        counts["services"] += len(plan.services)
        counts["guard_conditions"] += len(plan.guard_handles)
        plan.handles = (
            [e.handle for e, _ in plan.subscriptions.values()]
            + [e.handle for e, _ in plan.clients.values()]
            + [e.handle for e, _ in plan.services.values()]
            + [e.handle for e, _ in plan.timers.values()]
            + plan.guard_handles
            + [wt for wt, _ in plan.waitables]
            + [self._context.handle]
        )
        with self._context.handle:
            plan.wait_set = _rclpy.WaitSet(
                counts["subscriptions"],
                counts["guard_conditions"],
                counts["timers"],
                counts["clients"],
                counts["services"],
                counts["events"],
                self._context.handle,
            )
        self.plans_built += 1
        return plan

    def _tasks_in_progress(self) -> bool:
        with self._tasks_lock:
            if self._tasks:
                self._tasks = [t for t in self._tasks if not t[0].done()]
            return bool(self._tasks)

    def _wait_for_ready_callbacks(self, timeout_sec=None, nodes=None, condition=lambda: False):
        plain_timeout = timeout_sec is None or isinstance(timeout_sec, (int, float))
        if not plain_timeout or nodes is not None or self._tasks_in_progress():
            yield from super()._wait_for_ready_callbacks(timeout_sec, nodes, condition)
            return
        deadline = None if timeout_sec is None or timeout_sec < 0 else time.monotonic() + timeout_sec
        while not self._is_shutdown and not condition():
            plan = self._current_plan()
            left_ns = -1 if deadline is None else max(0, int((deadline - time.monotonic()) * 1e9))
            ready = None if plan is None else self._wait(plan, left_ns, enter=plan is not self._held)
            if ready is None:  # an entity was destroyed under the plan: gather again
                self._plan = None
                continue
            if not ready:  # a timeout, or the executor's own guard (a callback ended, a node changed)
                if deadline is not None and time.monotonic() >= deadline:
                    raise TimeoutException()
                continue
            for entity, node, take in ready:
                if entity.callback_group.can_execute(entity):
                    if isinstance(entity, (Subscription, Timer)) and not inspect.iscoroutinefunction(entity.callback):
                        entity._executor_event = True
                        yield _DirectCall(self, entity), entity, node
                    else:
                        yield self._make_handler(entity, node, take), entity, node
            return
        if self._is_shutdown:
            raise ShutdownException()
        if condition():
            raise ConditionReachedException()

    def _wait(self, plan: _Plan, timeout_ns: int, enter: bool) -> list | None:
        """One wait on the plan's entities: the ready ones as (entity, node, take), or None if a handle is gone.
        ``enter``: the handles are not held, enter them for this wait."""
        for gc, _ in plan.node_guards:  # triggered before, not taken yet: keep it ready
            if gc._executor_triggered:
                gc.trigger()
        if enter and not _enter(plan.handles):
            return None
        try:
            ws = plan.wait_set
            ws.clear_entities()
            for sub, _ in plan.subscriptions.values():
                ws.add_subscription(sub.handle)
            for cli, _ in plan.clients.values():
                ws.add_client(cli.handle)
            for srv, _ in plan.services.values():
                ws.add_service(srv.handle)
            for tmr, _ in plan.timers.values():
                ws.add_timer(tmr.handle)
            for gh in plan.guard_handles:
                ws.add_guard_condition(gh)
            for wt, _ in plan.waitables:
                wt.add_to_wait_set(ws)
            ws.wait(timeout_ns)
            if self._is_shutdown:
                raise ShutdownException()
            if not self._context.ok():
                raise ExternalShutdownException()
            guards_ready = set(ws.get_ready_entities("guard_condition"))
            for gc, _ in plan.node_guards:
                if gc.handle.pointer in guards_ready:
                    gc._executor_triggered = True
            ready = [(wt, node, self._take_waitable) for wt, node in plan.waitables if wt.is_ready(ws)]
            # a waitable's own entities are in the ready lists too, and not in the plan's lookups
            for ptr in ws.get_ready_entities("timer"):
                tmr, node = plan.timers.get(ptr, (None, None))
                if tmr is not None and tmr.handle.is_timer_ready():  # rcl may report a cancelled timer
                    ready.append((tmr, node, self._take_timer))
            ready += _lookup(plan.subscriptions, ws.get_ready_entities("subscription"), self._take_subscription)
            ready += [(gc, node, self._take_guard_condition) for gc, node in plan.node_guards if gc._executor_triggered]
            ready += _lookup(plan.clients, ws.get_ready_entities("client"), self._take_client)
            ready += _lookup(plan.services, ws.get_ready_entities("service"), self._take_service)
            return ready
        finally:
            if enter:
                _leave(plan.handles)


class _DirectCall:
    """A ready subscription's or timer's plain callback, called in place of rclpy's handler ``Task``; an exception
    raised by the callback leaves ``spin_once`` as it does from rclpy's handler."""

    __slots__ = ("executor", "entity")

    def __init__(self, executor: CachedWaitSetExecutor, entity) -> None:
        self.executor, self.entity = executor, entity

    def __call__(self) -> None:
        ex, entity = self.executor, self.entity
        group = entity.callback_group
        if ex._is_shutdown or not group.beginning_execution(entity):
            entity._executor_event = False
            return
        try:
            with ex._work_tracker:
                try:
                    args = _take(entity)
                finally:
                    entity._executor_event = False  # rclpy's fallback wait leaves out an entity while this is set
                if args is not None:
                    entity.callback(*args)
        finally:
            group.ending_execution(entity)

    def exception(self) -> None:
        return None

    def result(self) -> None:
        return None


def _take(entity) -> tuple | None:
    """A subscription's message (and info) or a timer's call, as rclpy's ``_take_*`` take them: the arguments of
    the callback, or None when there is nothing to run (no message, or the entity was destroyed)."""
    try:
        with entity.handle:
            if isinstance(entity, Subscription):
                info = entity.handle.take_message(entity.msg_type, entity.raw)
                if info is None:
                    return None
                return (info[0],) if entity._callback_type is Subscription.CallbackType.MessageOnly else info
            entity.handle.call_timer()
            return ()
    except InvalidHandle:
        return None


def _lookup(entities: dict, pointers, take) -> list:
    return [(*entities[p], take) for p in pointers if p in entities]


def _enter(handles: list) -> bool:
    """Mark every handle in use; False (and none left marked) if one was destroyed already."""
    for i, h in enumerate(handles):
        try:
            h.__enter__()
        except InvalidHandle:
            _leave(handles[:i])
            return False
    return True


def _leave(handles: list) -> None:
    for h in reversed(handles):
        h.__exit__(None, None, None)
