"""Write the plant (MJB) and loop parameters of a ``symosc simulate`` run for the C program.

    python examples/c/export.py [ROBOT] [--controller osc] [--scenario line] [--folder DIR] --out DIR

prints the two files and the generated controller folder to build the program against
(``cmake -DSYMOSC_CONTROLLER_DIR=...``). Exit code 2 with one line on bad input.
"""

from __future__ import annotations

import argparse
import sys

from symosc.errors import InputError
from symosc.sim.export import export_closed_loop


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("robot", nargs="?", default="panda",
                        help="built-in robot, robot folder or URDF (default panda)")
    parser.add_argument("--controller", default="osc", help="controller name (default osc)")
    parser.add_argument("--scenario", default="line", help="scenario name or TOML file (default line)")
    parser.add_argument("--folder", help="a generated controller folder (default: generate into the sim cache)")
    parser.add_argument("--out", required=True, help="output folder for plant.mjb and closed_loop.txt")
    args = parser.parse_args(argv)
    try:
        export = export_closed_loop(args.out, args.robot, args.controller, args.scenario, folder=args.folder)
    except InputError as error:
        print(f"error: {error}", file=sys.stderr)
        return 2
    print(f"model       {export.model}\nparameters  {export.params}\ncontroller  {export.folder}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
