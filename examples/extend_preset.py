"""A new preset: a named configuration, registered with one line.

A preset is the lowest layer of a config (then a TOML file, then ``--set``).  Registered,
its name works wherever a preset name does: ``load_config(name)``, ``--preset name`` on the
command line (in the process that registered it), and ``preset = "name"`` at the top of a
TOML file.  A name is bound once per process, to one config.

    python examples/extend_preset.py --out /tmp/preset-demo

It registers ``quick-noisy`` (the ``quick`` budget with twice the sensor noise and two
generations), shows it, and evolves with it through the command line's own entry point.
"""

from __future__ import annotations

import argparse
import tempfile
from pathlib import Path

from anticipate import config
from anticipate.cli import main as anticipate_main
from anticipate.protocol import runs

NOISY = config.register_preset(
    "quick-noisy",
    config.replace(config.preset("quick"), **{"sensors.noise_sigma": 0.06,
                                              "evolution.generations": 2}),
    "the quick budget with twice the sensor noise (sigma 0.06), 2 generations")


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--out", type=Path, default=None, help="output folder (default: a temp dir)")
    args = p.parse_args(argv)
    out = args.out or Path(tempfile.mkdtemp(prefix="extend-preset-"))
    out.mkdir(parents=True, exist_ok=True)

    for name, doc in config.PRESET_DOCS.items():  # what `anticipate config show --presets` lists
        print(f"preset {name:12s} {doc}")

    # a TOML file may name it too; its own keys override the preset's
    (out / "run.toml").write_text('preset = "quick-noisy"\n[run]\nseed = 3\n')
    cfg = config.load_config(file=out / "run.toml")
    assert cfg.sensors.noise_sigma == 0.06 and cfg.run.seed == 3

    # the command line accepts it: `anticipate evolve --preset quick-noisy ...`
    code = anticipate_main(["evolve", "--preset", "quick-noisy", "--arch", "reactive",
                            "--seed", "1", "--out", str(out / "run"), "--quiet"])
    stored = runs.stored_config(out / "run")  # the run directory's config.toml, read back
    print(f"evolve --preset quick-noisy: exit {code}, stored noise_sigma "
          f"{stored.sensors.noise_sigma}, generations {stored.evolution.generations}")
    return code


if __name__ == "__main__":
    raise SystemExit(main())
