"""What flipopt runs on besides its values and models, in one place: the stores that keep what is
computed once per machine (:mod:`~flipopt.runtime.disk_cache`: where, and the fingerprints that name an
entry), Ctrl-C that solvers cannot swallow (:mod:`~flipopt.runtime.interrupts`), the solvers' BLAS
threads (:mod:`~flipopt.runtime.solver_threads`) and modules a dependency imports but flipopt's path never
uses (:mod:`~flipopt.runtime.deferred`). Nothing here imports a solver at import time."""
