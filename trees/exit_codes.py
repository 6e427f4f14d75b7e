"""The exit codes of ``foldtree`` (README, "Exit codes"): what a script chaining runs reads.

0 completed; 1 failed (a run ended by a failure: a wait timed out, the robot could not be
confirmed at rest, an unexpected error); 2 bad input (nothing ran: a missing or malformed
file, a wrong option, a resume or replay onto other settings); 3 stopped by the operator
(STOP); 130 interrupted (Ctrl-C or SIGTERM, as a shell reports a SIGINT).
"""

from __future__ import annotations

EXIT_OK = 0
EXIT_FAILURE = 1
EXIT_BAD_INPUT = 2
EXIT_STOPPED = 3
EXIT_INTERRUPTED = 130

#: A run's exit code by its status (:data:`trees.run_options.RunStatus`).
EXIT_BY_STATUS: dict[str, int] = {
    "completed": EXIT_OK,
    "failed": EXIT_FAILURE,
    "stopped": EXIT_STOPPED,
    "interrupted": EXIT_INTERRUPTED,
}
