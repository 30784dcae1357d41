"""What every playground example shares: --size and --out on the command line."""
import argparse
from pathlib import Path

HERE = Path(__file__).resolve().parent


def options(description: str, size=(384, 384)):
    parser = argparse.ArgumentParser(description=description)
    parser.add_argument("--size", default=f"{size[0]}x{size[1]}", help="WxH")
    parser.add_argument("--out", default=str(HERE / "out"), help="folder for the pictures")
    parser.add_argument("--frames", type=int, default=24, help="frames of the animated examples")
    args = parser.parse_args()
    args.size = tuple(int(v) for v in args.size.lower().split("x"))
    args.out = Path(args.out)
    args.out.mkdir(parents=True, exist_ok=True)
    return args
