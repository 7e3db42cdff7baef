"""The plan manager: a plan of events and tasks that keeps the corridor choices open until
execution reaches them, a discrete-event executor with repair, and the simulated world it runs in.

Whole missions (scenario in, result out) live in :mod:`filterplan.missions`. Names are listed
in ``__init__.pyi`` and imported lazily (the executor pulls in the navigation kernels).

Examples
--------
>>> import filterplan.manager as manager
>>> "Executor" in manager.__all__
True
>>> sorted(manager.POLICIES)[:2]
['cheapest', 'informed']
"""

from __future__ import annotations

from filterplan._lazy import attach_stub

__getattr__, __dir__, __all__ = attach_stub(__name__, __file__)
