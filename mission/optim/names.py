"""The optimisers' names, apart from their code: the command line lists them without compiling anything
(importing :mod:`mission.optim.registry` loads numba and the kernels, a second of a cold start that
``mission map import`` or ``mission map check`` never needs)."""

ALGORITHMS = ("wca-hs", "wca", "hs", "fa", "cs", "ga", "de", "aco", "abc")
