"""One module per `vad` command: `add_arguments(parser)` and `run(args) -> int` (see vad/cli.py)."""
