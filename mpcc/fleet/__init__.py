"""Algorithm 1 of the paper for a fleet: the gate, the robots, the orchestrator, the result, its files.

- :mod:`.gate`: lines 8-10, :func:`reference_gate`;
- :mod:`.agents`: lines 3-7, each robot's local solve;
- :mod:`.steps`: lines 4-5 for one robot, as every execution path runs them;
- :mod:`.execution`: :class:`Execution`, where the solves run (serial, threads, processes);
- :mod:`.watchdog`, :mod:`.workers`: time-bounded solves in threads and in worker processes
  (:class:`WorkerPool`);
- :mod:`.safety`: buffered cells and safe fallbacks (``safety_radius``);
- :mod:`.simulate`: :func:`simulate_mpcc`, the orchestrator;
- :mod:`.prediction`: the reference rule ``"predicted"`` for a moving density;
- :mod:`.fixed_point`: the reference rule ``"fixed-point"`` (Lloyd's fixed point tracked);
- :mod:`.learning`: :class:`ActiveLearning`, coverage of a density learned while covering;
- :mod:`.recorder`: the arrays of a run while it runs;
- :mod:`.result`: :class:`FleetResult`;
- :mod:`.motion`: how the robots moved (:meth:`FleetResult.motion_summary`);
- :mod:`.io`: atomic files, metadata, package versions;
- :mod:`.checkpoint`: checkpoints of a run (a result plus the warm starts).
"""

from .execution import Execution
from .gate import GATE_TOL, reference_gate
from .learning import STRATEGIES, ActiveLearning, learned_density, regret_curve
from .result import FleetResult
from .simulate import simulate_mpcc
from .workers import WorkerPool

__all__ = ["ActiveLearning", "Execution", "FleetResult", "GATE_TOL", "STRATEGIES", "WorkerPool", "learned_density",
           "reference_gate", "regret_curve", "simulate_mpcc"]
