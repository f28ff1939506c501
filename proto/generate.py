"""Generate the Python message modules from proto/robot/**.proto and proto/foxglove/*.proto.

Uses the pinned protoc bundled in grpcio-tools (see requirements.lock), so the output is
reproducible. `python proto/generate.py` rewrites proto/python/; `--check` generates into a
temporary folder and exits 1 if the committed code differs (CI runs this).
"""

from __future__ import annotations

import argparse
import filecmp
import shutil
import sys
import tempfile
from pathlib import Path

PROTO_DIR = Path(__file__).resolve().parent
OUT_DIR = PROTO_DIR / "python"
PACKAGES = ("robot", "foxglove")


def generate(out: Path) -> None:
    from grpc_tools import protoc

    # foxglove/: Foxglove's well-known schemas, written beside ours in recordings
    sources = sorted(str(p.relative_to(PROTO_DIR)) for pkg in PACKAGES for p in (PROTO_DIR / pkg).rglob("*.proto"))
    if not sources:
        raise SystemExit("no .proto files under proto/robot")
    import grpc_tools

    include = Path(grpc_tools.__file__).parent / "_proto"
    args = ["protoc", f"-I{PROTO_DIR}", f"-I{include}", f"--python_out={out}", f"--pyi_out={out}", *sources]
    import os

    cwd = os.getcwd()
    os.chdir(PROTO_DIR)  # protoc records paths relative to -I; keep them stable
    try:
        rc = protoc.main(args)
    finally:
        os.chdir(cwd)
    if rc != 0:
        raise SystemExit(f"protoc failed with code {rc}")
    for pkg in PACKAGES:
        for d in [out / pkg, *[p for p in (out / pkg).rglob("*") if p.is_dir()]]:
            (d / "__init__.py").write_text("")


def tree_files(root: Path) -> set[str]:
    return {str(p.relative_to(root)) for p in root.rglob("*") if p.is_file() and "__pycache__" not in p.parts}


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--check", action="store_true", help="fail if proto/python is stale")
    opts = ap.parse_args()
    with tempfile.TemporaryDirectory() as tmp:
        tmp_out = Path(tmp)
        generate(tmp_out)
        if opts.check:
            new, old = tree_files(tmp_out), tree_files(OUT_DIR) if OUT_DIR.exists() else set()
            stale = sorted((new ^ old) | {f for f in new & old if not filecmp.cmp(tmp_out / f, OUT_DIR / f, shallow=False)})
            if stale:
                print("generated message code is stale; run `make proto` and commit:", *stale, sep="\n  ")
                return 1
            print(f"proto: {len(new)} generated files up to date")
            return 0
        if OUT_DIR.exists():
            shutil.rmtree(OUT_DIR)
        shutil.copytree(tmp_out, OUT_DIR)
        print(f"proto: generated {len(tree_files(OUT_DIR))} files in {OUT_DIR.relative_to(PROTO_DIR.parent)}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
