"""spirob-ensemble --out <ensemble.pt> [--bf16] [--source-correlation RHO] [--weights W,W,...] [--across-configs] [--data-limits DATASET] <member.pt> <member.pt> [...] | --member I --out <member.pt> <ensemble.pt>

Bundles checkpoints of one config and one dataset, trained with different ``--seed``s, into one
checkpoint that samples as a mixture (forecaster.EnsembleForecaster: the K samples split over the
members evenly, or in proportion to ``--weights``, one number per member). ``--bf16``: the bundle
samples with sampling.bf16 (the compiled rollout's hidden-layer matmuls in bf16;
config.SamplingConfig); ``--source-correlation``: with its rollout sources an AR(1) process over
the transitions (the same); the members' weights unchanged. One ensemble file instead of the
members: its members re-bundled with the sampling and weights asked for (``spirob-ensemble --out
new.pt --source-correlation 0.65 old.pt``; their record kept). ``--member I`` with one ensemble file
writes its member I (from 0) as a checkpoint of its own (``spirob-ensemble --member 1 --out
m1.pt shipped.pt``: to score one member of a shipped file). ``--across-configs``: members of
different training configs (one model type, dataset and sampling config), a mixture of recipes.
``--data-limits DATASET``: the members' eq.-12 projection widened to the joint range of DATASET's
training split (model.projection_limits "data", what the trainer stores when a config asks for it;
for members trained with the nominal limits, e.g. ``spirob-ensemble --out new.pt --data-limits
bags/actuation_disturbance old.pt``).
Exit codes: 0 written, 2 members that do not form an ensemble (another config or dataset, a
missing or unreadable file), with a message saying which.
"""
from __future__ import annotations

import argparse
import sys
from pathlib import Path

from ..checkpoint import CheckpointError, extract_member, read_checkpoint, save_ensemble


def _weights(text: str) -> list[float]:
    try:
        return [float(w) for w in text.split(",")]
    except ValueError:
        raise argparse.ArgumentTypeError(f"not comma-separated numbers: {text!r}") from None


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="spirob-ensemble", description=__doc__.splitlines()[0])
    parser.add_argument("members", nargs="+", type=Path,
                        help="member checkpoints (at least 2), or one ensemble to re-bundle")
    parser.add_argument("--out", required=True, type=Path, help="ensemble checkpoint to write")
    parser.add_argument("--bf16", action="store_true",
                        help="sample with sampling.bf16: the compiled rollout's hidden-layer matmuls in bf16")
    parser.add_argument("--source-correlation", type=float, default=None, metavar="RHO",
                        help="sample with sampling.source_correlation RHO: each rollout transition's source "
                             "correlated RHO with the previous one's (an AR(1) process in time)")
    parser.add_argument("--source-scale", type=float, default=None, metavar="S",
                        help="sample with sampling.source_scale S: every source draw multiplied by S > 0")
    parser.add_argument("--weights", type=_weights, default=None, metavar="W,W,...",
                        help="the members' shares of the K samples, one positive number per member, in member "
                             "order, e.g. 2,2,1 (default: equal)")
    parser.add_argument("--across-configs", action="store_true",
                        help="members may come from different training configs (one model type, dataset and "
                             "sampling config): a mixture of two recipes' bundles")
    parser.add_argument("--data-limits", type=Path, default=None, metavar="DATASET",
                        help="project onto the joint range of DATASET's training split (model.projection_limits "
                             "data) instead of the members' nominal limits")
    parser.add_argument("--member", type=int, default=None, metavar="I",
                        help="with one ensemble file and no other option: write its member I (from 0) as a "
                             "checkpoint of its own")
    args = parser.parse_args(argv)
    if args.member is not None and (len(args.members) != 1 or args.bf16 or args.source_correlation is not None
                                    or args.source_scale is not None or args.weights or args.across_configs
                                    or args.data_limits is not None):
        print("spirob-ensemble: error: --member takes one ensemble file and no other option", file=sys.stderr)
        return 2
    sampling = {**({"bf16": True} if args.bf16 else {}),
                **({} if args.source_correlation is None else {"source_correlation": args.source_correlation}),
                **({} if args.source_scale is None else {"source_scale": args.source_scale})}
    try:
        if args.member is not None:
            extract_member(args.out, args.members[0], args.member)
            print(f"spirob-ensemble: member {args.member} of {args.members[0]} -> {args.out}")
            return 0
        n_members = len(read_checkpoint(save_ensemble(args.out, args.members, sampling or None, args.weights,
                                                      args.across_configs, limits_from=args.data_limits))["members"])
    except CheckpointError as err:
        print(f"spirob-ensemble: error: {err}", file=sys.stderr)
        return 2
    said = [*(["bf16 sampling"] if args.bf16 else []), *(["across configs"] if args.across_configs else []),
            *([f"weights {' '.join(f'{w:g}' for w in args.weights)}"] if args.weights else []),
            *([f"source correlation {args.source_correlation:g}"] if args.source_correlation is not None else []),
            *([f"source scale {args.source_scale:g}"] if args.source_scale is not None else []),
            *([f"projection limits of {args.data_limits}"] if args.data_limits is not None else [])]
    print(f"spirob-ensemble: {n_members} members -> {args.out}" + (f" ({', '.join(said)})" if said else ""))
    return 0


if __name__ == "__main__":
    sys.exit(main())
