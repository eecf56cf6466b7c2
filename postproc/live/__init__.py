"""LIGGGHTS in-process: the impact deck stepped from Python, every step analysed in memory.

The paper computes its energies, transfers and openings "for each timestep"; text dumps every
step cost about 27x the run. Here the post-processor drives LIGGGHTS through its C library
(``libliggghts.so.3``, LAMMPS-style interface, bound with :mod:`ctypes`): it runs the very same
``decks/impact.lig`` with ``LIVE = 1`` (the deck stops after its set-up), then steps it with
``run 1 pre no post no`` and hands each step's particles and contacts to the analyses as a
:class:`~postproc.run.Run` frame source (:class:`LiveSource`), exactly like frames read from
dumps. At the end it runs ``decks/setup/finish.lig`` (end reason, final state, last line).

How a compute is current when read this way (LIGGGHTS 3.8.0, ``library.cpp``):
``lammps_extract_compute(ptr, "contacts", 2, 2)`` calls ``compute_local()`` when the compute
is stale; filling it re-evaluates the pair forces with history update and force application
off, so the trajectory is unchanged. The C interface does not give the local array's row
count: ``compute reduce sum`` and ``ave`` of ``c_contacts[1]`` (particle ids, never 0) give it
as sum / ave, and evaluating them first makes the contacts current, so they are computed once
per step. Atoms are re-ordered by LIGGGHTS from time to time: ids and views are re-read after
every step. A set-up (``run 0 post no``) precedes the loop; every step skips it (``pre no``),
which leaves the trajectory identical to the deck's own chunked loop
(``tests/integration/test_live.py`` compares final states bit for bit).

A LIGGGHTS error inside ``lammps_command`` ends the process with status 1 and no Python
exception, so :func:`run_live` runs LIGGGHTS and the analyses in a child process; the parent
surfaces the ERROR lines of LIGGGHTS's logs. Serial only: under MPI each rank would hold its
own atoms and contacts.
"""

from postproc.live.driver import STATE_NAME, STEP_LOG, liggghts_error, run_live, saved_states
from postproc.live.library import Liggghts, LiveError
from postproc.live.source import FrameBuilder, LiveSource, RawStep, Stepper

__all__ = ["FrameBuilder", "LiveError", "LiveSource", "Liggghts", "RawStep", "STATE_NAME",
           "STEP_LOG", "Stepper", "liggghts_error", "run_live", "saved_states"]
