"""``python -m symosc.reproduce fig2|fig4|admittance|wu|basso [--out DIR] [--quick]``: run one reproduction and
print the path of its Markdown report."""

from __future__ import annotations

import argparse
from pathlib import Path

import symosc.reproduce


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="python -m symosc.reproduce",
                                     description=symosc.reproduce.__doc__.split("\n\n")[0])
    parser.add_argument("figure", choices=("fig2", "fig4", "admittance", "wu", "basso"))
    parser.add_argument("--out", type=Path, default=Path("reports"), help="report folder (default: reports/)")
    parser.add_argument("--quick", action="store_true", help="wu, basso: short runs (the test's path)")
    args = parser.parse_args(argv)
    if args.figure == "basso":
        from symosc.reproduce.basso import reproduce
        _, path = reproduce(args.out, quick=args.quick)
    elif args.figure == "wu":
        from symosc.reproduce.wu import reproduce
        _, path = reproduce(args.out, quick=args.quick)
    elif args.figure == "admittance":
        from symosc.reproduce.admittance import reproduce
        _, path = reproduce(args.out)
    else:
        from symosc.reproduce.vuong import fig2, fig4
        _, path = (fig2 if args.figure == "fig2" else fig4)(args.out)
    print(path)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
