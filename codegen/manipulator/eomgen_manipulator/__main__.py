"""`python -m eomgen_manipulator --members 2 --segments 4 --type T1 [--spec spec.toml] -o models/NAME.toml`"""

from __future__ import annotations

import argparse
import os
import sys
import tempfile
from pathlib import Path

from .spec import SpecError, build_design
from .writer import write_model


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(
        prog="python -m eomgen_manipulator",
        description="Write a model file of a flexible manipulator (members cut into rigid segments "
                    "joined by elastic passive joints; docs/flexible-manipulators.md).")
    parser.add_argument("--members", type=int, required=True, help="number of members n (>= 1)")
    parser.add_argument("--segments", type=int, required=True,
                        help="segments per member nseg (>= 1): one active segment, nseg-1 passive joints")
    parser.add_argument("--type", dest="analysis", required=True, help="analysis type T1, T2 or T3")
    parser.add_argument("--spec", help="spec file (TOML) with geometry, material and friction")
    parser.add_argument("--name", help="model name (default: the output file's stem)")
    parser.add_argument("-o", "--output", required=True, help="model file to write")
    args = parser.parse_args(argv)

    out = Path(args.output)
    name = args.name if args.name is not None else out.stem
    try:
        design = build_design(name=name, members=args.members, segments=args.segments,
                              analysis=args.analysis, spec_path=args.spec,
                              name_field="--name" if args.name is not None else "-o (file stem: the model name)")
    except SpecError as e:
        print(f"eomgen_manipulator: {e}", file=sys.stderr)
        return 2
    command = f"python -m eomgen_manipulator --members {args.members} --segments {args.segments} --type {design.analysis}"
    if args.spec:
        command += f" --spec {args.spec}"
    if args.name is not None:
        command += f" --name {args.name}"
    command += f" -o {args.output}"
    text = write_model(design, command)
    # write to a temporary file beside the output, then rename: nothing half-written
    directory = out.parent if str(out.parent) else Path(".")
    if not directory.is_dir():
        print(f"eomgen_manipulator: {out}: -o = {args.output}: directory {directory} does not exist", file=sys.stderr)
        return 2
    fd, tmp = tempfile.mkstemp(dir=directory, prefix=f".{out.name}.", suffix=".tmp")
    try:
        with os.fdopen(fd, "w", encoding="utf-8") as fh:
            fh.write(text)
        os.replace(tmp, out)
    except BaseException:
        os.unlink(tmp)
        raise
    return 0


if __name__ == "__main__":
    sys.exit(main())
