"""python -m rins == the rins command."""

import sys

EXIT_INTERRUPTED = 130  # cli.errors.EXIT_INTERRUPTED, before anything is imported

try:
    from .cli import main
except KeyboardInterrupt:  # Ctrl-C while Python is still loading the command: the same one line
    sys.stderr.write("rins: interrupted\n")
    sys.exit(EXIT_INTERRUPTED)

code = main()
if code == EXIT_INTERRUPTED:
    # CPython (3.11-3.13) marks a KeyboardInterrupt that passed through exec()
    # or eval() of a string -- dataclasses, namedtuple and numba make their
    # functions so, at import -- as unhandled even when run_guarded caught it
    # afterwards, and `python -m` then ends by SIGINT (-2) instead of exiting
    # with the code.  Running a string clears the mark (pythonrun.c,
    # run_eval_code_obj); the installed `rins` script exits before the check.
    exec("")
sys.exit(code)
