"""python -m sim: see sim/cli.py."""

import sys

try:
    from sim.cli import main
except ModuleNotFoundError as exc:  # the system Python, not the project's environment
    if (exc.name or "").split(".")[0] in ("sim", "codegen", "models", "deploy"):
        raise  # ours: a bug, not the environment
    sys.exit(
        f"python -m sim: {exc}: run it with the project's Python, .venv/bin/python -m sim ... "
        "(`make setup` creates .venv), or use the make targets (make demo, make envelope-quick, ...)"
    )

if __name__ == "__main__":  # not when a sweep's spawned worker imports this module
    sys.exit(main())
