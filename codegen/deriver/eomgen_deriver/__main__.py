"""Command line: `python -m eomgen_deriver derive MODEL.toml [MODEL.toml ...]`.

Derives every model in both modes, writes `<out-dir>/<module>.json` (the IR, docs/ir.md) and
`<c-dir>/<module>.c` (CasADi's C code), and prints op counts and file names per module. A bad
model: its message on stderr, exit status 2, nothing written (all outputs go to temporary files
that are renamed only when every module has been derived).
"""

import argparse
import os
import sys
import tempfile
import time
from pathlib import Path

from .ccode import c_source
from .derive import MODES, DeriveError, cheapest, derive_candidates
from .ir import IrError, casadi_op_count, ir_text, module_ir
from .model import ModelError, load_model


def relative_name(path: Path, root: Path) -> str:
    """`path` relative to `root` with `/` separators (as the IR records it); a file outside
    `root` as given."""
    resolved, base = path.resolve(), root.resolve()
    if resolved.is_relative_to(base):
        return resolved.relative_to(base).as_posix()
    return path.as_posix()


def derive_files(models: list[Path], root: Path, out_dir: Path, c_dir: Path | None, log=print) -> list[Path]:
    """Derives `models` and writes their files; returns the written paths. Raises ModelError,
    DeriveError or IrError before anything is written."""
    outputs: list[tuple[Path, str]] = []
    for path in models:
        shown = relative_name(path, root)
        model = load_model(path, shown_as=shown)
        data = path.read_bytes()
        for name in model.unused_parameters():
            print(f"{shown}: warning: parameter {name} is not used by any field", file=sys.stderr)
        for mode in MODES:
            start = time.perf_counter()
            candidates = derive_candidates(model, mode)
            module = cheapest(candidates)
            if len(candidates) > 1:
                routes = ", ".join(f"{m.strategy} {casadi_op_count(m.functions[0])}" for m in candidates)
                log(f"{module.name}: routes (mass_matrix_and_bias CasADi ops): {routes}; kept {module.strategy}")
            doc = module_ir(module, shown, data)
            elapsed = time.perf_counter() - start
            outputs.append((out_dir / f"{module.name}.json", ir_text(doc)))
            files = [str(out_dir / f"{module.name}.json")]
            if c_dir is not None:
                outputs.append((c_dir / f"{module.name}.c", c_source(module)))
                files.append(str(c_dir / f"{module.name}.c"))
            counts = ", ".join(f"{f['name']} {f['casadi_op_count']} CasADi ops ({len(f['ops'])} IR ops with inputs and constants)" for f in doc["functions"])
            log(f"{module.name}: {counts}; derived in {elapsed:.2f} s -> {', '.join(files)}")
    written = []
    temps = []
    try:
        for target, text in outputs:
            target.parent.mkdir(parents=True, exist_ok=True)
            fd, tmp = tempfile.mkstemp(prefix=f".{target.name}.", dir=target.parent)
            with os.fdopen(fd, "w", encoding="utf-8", newline="\n") as fh:
                fh.write(text)
            os.chmod(tmp, 0o644)
            temps.append((Path(tmp), target))
        for tmp, target in temps:
            os.replace(tmp, target)
            written.append(target)
    finally:
        for tmp, _ in temps:
            if tmp.exists():
                tmp.unlink()
    return written


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(prog="eomgen_deriver", description="Model file -> equations of motion -> IR")
    sub = parser.add_subparsers(dest="command", required=True)
    d = sub.add_parser("derive", help="derive models and write their IR and CasADi C code")
    d.add_argument("models", nargs="+", type=Path, help="model files (TOML)")
    d.add_argument("--out-dir", type=Path, default=Path("generated/ir"), help="IR directory")
    d.add_argument("--c-dir", type=Path, default=None, help="directory of CasADi's C code (omitted: none)")
    d.add_argument("--root", type=Path, default=Path.cwd(), help="repository root (model_file is relative to it)")
    args = parser.parse_args(argv)
    try:
        derive_files(args.models, args.root, args.out_dir, args.c_dir)
    except (ModelError, DeriveError, IrError) as e:
        print(e, file=sys.stderr)
        return 2
    return 0


if __name__ == "__main__":
    sys.exit(main())
