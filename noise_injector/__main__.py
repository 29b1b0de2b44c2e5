"""`python -m noise_injector psd [--out F]` draws Fig. 1; with --ros-args it is the node."""

import argparse
import sys
from pathlib import Path


def psd_command(argv: list[str]) -> int:
    parser = argparse.ArgumentParser(prog="python -m noise_injector psd",
                                     description="Draw the five noise PSDs on one log-log plot.")
    parser.add_argument("--out", type=Path, default=Path("noise_psd.png"),
                        help="figure file; an .svg beside it too (default noise_psd.png)")
    parser.add_argument("--sample-time", type=float, default=0.1, help="Ts in s (default 0.1)")
    parser.add_argument("--seed", type=int, default=0)
    args = parser.parse_args(argv)
    from noise_injector.spectrum import plot_psds
    for path in plot_psds(args.out, args.sample_time, seed=args.seed):
        print(path)
    return 0


if len(sys.argv) > 1 and sys.argv[1] == "psd":
    sys.exit(psd_command(sys.argv[2:]))

from noise_injector.node import main  # noqa: E402
from quadsil.contract.signals import exit_now  # noqa: E402

exit_now(main())
