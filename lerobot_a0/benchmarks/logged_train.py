"""``lerobot-train`` that also writes its logged metrics, one JSON line per log step:

    python -m lerobot_a0.benchmarks.logged_train METRICS.jsonl <lerobot-train arguments>

At every log step LeRobot calls ``logging.info(train_tracker)`` with the `MetricsTracker` itself as
the message; a filter on the root logger sees it before any handler formats it, and appends
``MetricsTracker.to_dict()`` (steps, samples, samples_per_s, update_s, dataloading_s, loss, lr, ...)
to ``METRICS.jsonl``. A filter rather than a handler: LeRobot's ``init_logging`` clears the root
logger's handlers, not its filters. The file is appended to, so a resumed run continues it.
"""

from __future__ import annotations

import json
import logging
import sys
from pathlib import Path


class MetricsFile(logging.Filter):
    """Appends every logged `MetricsTracker` to a JSON-lines file; lets every record through."""

    def __init__(self, path: str | Path):
        super().__init__()
        self.path = Path(path)

    def filter(self, record: logging.LogRecord) -> bool:
        from lerobot.utils.logging_utils import MetricsTracker

        if isinstance(record.msg, MetricsTracker):
            # Averages may be 0-d tensors: written as plain numbers.
            line = json.dumps(record.msg.to_dict(), default=float)
            with self.path.open("a") as handle:
                handle.write(line + "\n")
        return True


def main(argv: list[str] | None = None) -> None:
    argv = sys.argv[1:] if argv is None else argv
    if not argv or argv[0].startswith("-"):
        sys.exit(
            "usage: python -m lerobot_a0.benchmarks.logged_train METRICS.jsonl <lerobot-train arguments>"
        )
    metrics, *arguments = argv
    Path(metrics).parent.mkdir(parents=True, exist_ok=True)
    logging.getLogger().addFilter(MetricsFile(metrics))
    from lerobot.scripts.lerobot_train import main as lerobot_train

    sys.argv = ["lerobot-train", *arguments]  # LeRobot's config parser reads sys.argv
    lerobot_train()


if __name__ == "__main__":
    main()
