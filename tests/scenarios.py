"""Independent real-time scenarios run side by side: what a parametrized MAVLink test waits for is mostly sleep.

A module-scoped fixture starts every parameter's scenario at once in a thread pool (each with its own rover, proxy,
ports and bridge process) when the first of them is requested; each parametrized test then takes the outcome of
its own scenario with :meth:`Scenarios.result`, so every assertion stays in its scenario and a failure is reported
by the test of that parameter, its message naming the scenario. Scenarios share nothing but the machine.
"""

from __future__ import annotations

from collections.abc import Callable, Hashable, Iterator, Mapping
from concurrent.futures import Future, ThreadPoolExecutor
from functools import partial
from typing import Any

import pytest
from timing import scaled


class Scenarios:
    """Run ``scenarios`` (key -> a function of no arguments) concurrently, at most ``workers`` at a time.

    Parameters
    ----------
    scenarios : mapping
        Key (the test's parameter) -> the scenario: a callable running it to the end, asserting as it goes, and
        returning what the test checks afterwards (or None).
    workers : int, optional
        Threads in the pool; all scenarios at once when None.
    """

    def __init__(self, scenarios: Mapping[Hashable, Callable[[], Any]], workers: int | None = None):
        self._pool = ThreadPoolExecutor(max_workers=workers or len(scenarios), thread_name_prefix="scenario")
        self._futures: dict[Hashable, Future] = {key: self._pool.submit(fn) for key, fn in scenarios.items()}

    def result(self, key: Hashable, timeout: float = 300.0) -> Any:
        """The scenario's return value, once it has finished.

        Parameters
        ----------
        key : hashable
            The scenario's key.
        timeout : float, default 300
            Seconds (scaled by ``NONHOLO_TEST_TIME_SCALE``) to wait at most; every wait inside a scenario is bounded
            too, this only guards against a scenario that never ends.

        Returns
        -------
        object
            What the scenario returned.

        Raises
        ------
        AssertionError
            Naming the scenario when it failed (the scenario's own exception chained as the cause, its traceback
            shown by pytest).
        """
        try:
            return self._futures[key].result(timeout=scaled(timeout))
        except Exception as exc:
            raise AssertionError(f"scenario {key!r} failed: {type(exc).__name__}: {exc}") from exc

    def close(self) -> None:
        """Wait for every scenario to end (none is abandoned: each owns processes and sockets)."""
        self._pool.shutdown(wait=True)

    def __enter__(self) -> Scenarios:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()


def selected(request: Any, test: str, param: str) -> list[Any]:
    """The values of ``param`` of the parametrized ``test`` that this session runs (after ``-k`` / ``-m``).

    Parameters
    ----------
    request : pytest.FixtureRequest
        The module fixture's request.
    test : str
        The test function's name.
    param : str
        The parameter's name.

    Returns
    -------
    list
        The parameter values in collection order (the very objects given to ``parametrize``).
    """
    return [item.callspec.params[param] for item in request.session.items
            if getattr(item, "originalname", None) == test and item.module is request.module]


def side_by_side(name: str, test: str, param: str, scenario: Callable[[Any], Any]) -> Any:
    """A module-scoped fixture ``name`` running ``scenario(value)`` for every selected value of ``param`` of
    ``test``, all at once; it yields the started :class:`Scenarios`.

    Parameters
    ----------
    name : str
        The fixture's name (the parametrized test asks for it).
    test : str
        The parametrized test's name.
    param : str
        Its parameter, the key of each scenario.
    scenario : callable
        ``scenario(value)`` runs one.

    Returns
    -------
    pytest fixture
        Assign it to a module-level name so that pytest collects it.
    """

    @pytest.fixture(scope="module", name=name)
    def runs(request: Any) -> Iterator[Scenarios]:
        values = selected(request, test, param)
        with Scenarios({value: partial(scenario, value) for value in values}) as started:
            yield started

    return runs
