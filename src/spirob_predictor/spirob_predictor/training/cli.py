"""spirob-train --config config/train/<name>.yaml --data bags/<dataset> --out <checkpoint.pt>

Data-parallel: ``torchrun --nproc_per_node N -m spirob_predictor.training.cli ...`` (gloo, CPU).
Exit codes: 0 done, 2 bad arguments, config or data (with a message saying what is wrong).
"""
from __future__ import annotations

import argparse
import sys
from pathlib import Path

from ..checkpoint import CheckpointError
from ..config import ConfigError, ExperimentConfig
from ..data.dataset import DatasetError


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(prog="spirob-train", description=__doc__.splitlines()[0])
    parser.add_argument("--config", required=True, type=Path, help="training config YAML (config/train/*.yaml)")
    parser.add_argument("--data", required=True, type=Path, help="dataset folder with robot.yaml, train/, dev/")
    parser.add_argument("--out", required=True, type=Path, help="checkpoint file to write (the best on dev)")
    parser.add_argument("--resume", action="store_true", help="continue from <out stem>.state.pt")
    parser.add_argument("--debug", action="store_true", help="a few steps per stage (tests, smoke runs)")
    parser.add_argument("--seed", type=int, default=None, help="override train.seed")
    parser.add_argument("--no-progress", action="store_true", help="no tqdm bars")
    parser.add_argument("--threads", type=int, default=None,
                        help="torch intra-op threads per process (on a shared 2-core machine 1 is often "
                             "much faster than 2: waiting OpenMP threads stall under load)")
    return parser


def main(argv: list[str] | None = None) -> int:
    args = build_parser().parse_args(argv)
    try:
        cfg = ExperimentConfig.load(args.config)
        if args.seed is not None:
            cfg.train.seed = args.seed
        if args.threads is not None and args.threads < 1:
            raise ConfigError(f"--threads must be >= 1, got {args.threads}")
        from .trainer import Trainer  # torch import after argument checks: fast --help and errors

        if args.threads is not None:
            import torch

            torch.set_num_threads(args.threads)

        trainer = Trainer(cfg, args.data, args.out, debug=args.debug, resume=args.resume,
                          progress=not args.no_progress)
        try:
            trainer.run()
        finally:
            trainer.dist.close()
    except (ConfigError, DatasetError, CheckpointError, FileNotFoundError) as err:
        print(f"spirob-train: error: {err}", file=sys.stderr)
        return 2
    return 0


if __name__ == "__main__":
    sys.exit(main())
