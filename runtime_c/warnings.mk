# The compiler warning policy of every build of the controller, written once here and read by
# runtime_c/Makefile, runtime_c/CMakeLists.txt, runtime_c/fuzz/Makefile, the top-level Makefile
# (plant loop) and codegen/emit/fmu_build.py (the FMUs). Our code builds with every warning an
# error; code we do not write is spared only the warnings its generator triggers by design: OSQP
# (its sources and the generated *workspace*.c) leaves struct fields to their zero default, mixes
# && with || unbracketed, has empty bodies and keeps helpers and parameters its embedded mode does
# not use; CasADi's *_functions.c take work arrays they may not use.
# The readers parse exactly `NAME := flags`, one a line.
WARN         := -Wall -Wextra -Werror
OSQP_FLAGS   := -Wno-missing-field-initializers -Wno-parentheses -Wno-unused-function -Wno-unused-parameter -Wno-empty-body
CASADI_FLAGS := -Wno-unused-parameter
