"""Benchmarking: ``symosc bench`` and the code it times the generated controller with.

- :mod:`~symosc.benchmarking.states`: the shared random states, their flat C layout,
  the relative error measure and the ``talos`` benchmark robot;
- :mod:`~symosc.benchmarking.timing`: generated functions timed in a C loop and batched;
- :mod:`~symosc.benchmarking.pinocchio_cpp`: the hand-written Pinocchio C++ baseline;
- :mod:`~symosc.benchmarking.python_contenders`: Pinocchio/MuJoCo + numpy and symosc
  called from Python;
- :mod:`~symosc.benchmarking.bench`: one run of all contenders, the table and the JSON.

Benchmarking depends on code generation, never the other way round.
"""
