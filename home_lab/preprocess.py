"""Preprocess a data set into the sample cache: ``python -m home_lab.preprocess data=...``."""

from __future__ import annotations

import hydra
from hydra.utils import instantiate
from omegaconf import DictConfig
from rich.console import Console
from rich.table import Table

from home_lab.config import CONFIG_DIR
from home_lab.data.preprocess import Summary, preprocess_split


def summary_table(summaries: list[Summary]) -> Table:
    """A rich table of what each split wrote and skipped."""
    table = Table(title="preprocessing summary")
    for col in ("split", "written", "skipped", "shards (reused)", "KB/sample", "cache"):
        table.add_column(col)
    for s in summaries:
        skipped = ", ".join(f"{k}: {v}" for k, v in sorted(s.skipped.items())) or "0"
        per = s.bytes / max(s.written, 1) / 1024
        table.add_row(
            s.split,
            str(s.written),
            skipped,
            f"{s.shards} ({s.shards_reused})",
            f"{per:.1f}",
            s.cache_dir,
        )
    return table


@hydra.main(version_base="1.3", config_path=CONFIG_DIR, config_name="preprocess")
def main(cfg: DictConfig) -> None:
    console = Console(stderr=True)
    data = cfg.data
    source = instantiate(data.source)
    opts = instantiate(data.sample_options)
    summaries = [
        preprocess_split(
            source,
            split,
            data.cache_root,
            opts,
            data.shard_size,
            data.preprocess_workers,
            data.on_error,
            console,
        )
        for split in cfg.splits
    ]
    console.print(summary_table(summaries))
    for s in summaries:
        for example in s.examples:
            console.print(f"[yellow]skipped[/yellow] {example}")


if __name__ == "__main__":
    main()
