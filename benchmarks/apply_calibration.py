"""Make a calibration's point estimate the simulator's shipped defaults (#24).

Run:  python benchmarks/apply_calibration.py CALIBRATION_DIR   (then review the diff)

Reads CALIBRATION_DIR/posterior.json (``briq calibrate --out CALIBRATION_DIR``), takes
its point estimate (``point``: the particle ``briq.abcsmc.choose_point`` chose) rounded
to three significant digits, and writes it as:

- the default of the field in ``briq/sim/model.py`` (``insect.*``, ``robot.*``);
- the default of the field in ``briq/geometry/maze.py`` (``maze.*``);
- the ``default`` of the parameter in ``briq/data/calibration_priors.toml``;

and copies posterior.json to ``briq/data/calibration_posterior.json`` (what
``briq calibrate report`` and ``predict`` read without a folder). The maze's defaults
are written with ``--maze`` only; the arena files ``maze_ch4.toml`` and
``arena_ch5.toml`` are then rebuilt by hand to match (their comments say what each
number means; tests/unit/test_maze_geometry.py and test_arenas.py fail until they
do). Only source text changes; nothing here is imported by briq.
"""

from __future__ import annotations

import argparse
import json
import re
import shutil
from pathlib import Path

from briq import calibration as cal

ROOT = Path(__file__).resolve().parent.parent


def _set_field(text: str, field: str, value: float, where: str) -> str:
    pattern = re.compile(rf"^(    {re.escape(field)}: float = )([-0-9.e]+)", re.M)
    if len(pattern.findall(text)) != 1:
        raise SystemExit(f"{where}: no single default of {field}")
    return pattern.sub(lambda m: f"{m.group(1)}{value!r}", text)


def _set_prior(text: str, name: str, value: float) -> str:
    pattern = re.compile(rf'(\["{re.escape(name)}"\]\ndefault = )([-0-9.e]+)')
    if len(pattern.findall(text)) != 1:
        raise SystemExit(f"calibration_priors.toml: no single default of {name}")
    return pattern.sub(lambda m: f"{m.group(1)}{value!r}", text)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("folder")
    ap.add_argument("--maze", action="store_true", help="also write the maze's defaults")
    args = ap.parse_args()
    src = Path(args.folder) / "posterior.json"
    post = cal.posterior_from_dict(json.loads(src.read_text(encoding="utf-8")), str(src))
    doc = json.loads(src.read_text(encoding="utf-8"))
    est = {k: cal.shipped_value(float(doc["point"][k])) for k in post.names}
    model = ROOT / "briq/sim/model.py"
    maze = ROOT / "briq/geometry/maze.py"
    priors = ROOT / "briq/data/calibration_priors.toml"
    mt, gt, pt = model.read_text(), maze.read_text(), priors.read_text()
    for name, v in est.items():
        group, _, field = name.rpartition(".")
        if group == "maze":
            if not args.maze:
                print(f"{name}: point {v!r} (not written: --maze)")
                continue
            gt = _set_field(gt, field, v, "maze.py")
        else:
            mt = _set_field(mt, field, v, "model.py")
        pt = _set_prior(pt, name, v)
        print(f"{name}: {v!r}")
    model.write_text(mt)
    maze.write_text(gt)
    priors.write_text(pt)
    shutil.copyfile(src, ROOT / "briq/data/calibration_posterior.json")


if __name__ == "__main__":
    main()
