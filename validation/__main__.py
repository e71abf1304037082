"""The main job: ``python -m validation`` writes ``validation/REPORT.md`` and its figures.

    python -m validation                  # quick: coarse octants, small packings, committed dataset
    python -m validation --full           # paper resolution, ~30 h of single-thread FEM; resumable
    python -m validation --work DIR       # keep (and reuse) the runs in DIR
    python -m validation --report PATH    # write the report elsewhere (figures beside it in report/)
"""

import argparse
import os
import sys


def main(argv=None):
    parser = argparse.ArgumentParser(prog="python -m validation", description=__doc__.splitlines()[0])
    parser.add_argument("--full", action="store_true",
                        help="rerun the FEM at n = 12, 16, 24 and the DEM at N = 2000 (hours; resumable)")
    parser.add_argument("--work", default=None,
                        help="directory of the runs (quick: a temporary one; full: runs/validation-full)")
    parser.add_argument("--report", default=None, help="path of REPORT.md (default: validation/REPORT.md)")
    args = parser.parse_args(argv)
    os.environ.setdefault("VTK_DEFAULT_OPENGL_WINDOW", "vtkEGLRenderWindow")
    from densecontact import DivergenceError

    from .pipeline import run_validation

    try:
        run_validation("full" if args.full else "quick", args.work, args.report,
                       log=lambda line: print(line, flush=True))
    except DivergenceError as error:
        parser.exit(3, f"a validation run diverged: {error}\n")
    except KeyboardInterrupt:
        parser.exit(130, "interrupted; with --work DIR a rerun continues from the finished and "
                         "checkpointed runs\n")
    return 0


if __name__ == "__main__":
    sys.exit(main())
