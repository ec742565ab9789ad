"""The benchmarks' shared report helpers: rates as percentages and the loss table that shows whether
a training had converged."""

import pytest

from lerobot_a0.benchmarks.report import loss_at, loss_table, percent


def test_percent_rounds_a_rate_and_leaves_a_missing_one_blank():
    assert percent(0.283) == "28%" and percent(None) == ""


def test_the_loss_table_reads_each_curve_at_its_quarters_and_the_last_quarters_change():
    falling = [[step, 1.0 / step] for step in range(10, 1010, 10)]  # still falling at the end
    flat = [[step, 0.05] for step in range(20, 420, 20)]  # converged
    assert loss_at(falling, 0.0) == pytest.approx(0.1) and loss_at(falling, 0.5) == pytest.approx(1 / 500)
    table = loss_table({"a0": flat, "diffusion": falling, "not trained": []}).splitlines()
    assert table[0] == "| training | logged to step | 0% | 25% | 50% | 75% | 100% | last quarter |"
    assert table[2] == "| a0 | 400 | 0.05 | 0.05 | 0.05 | 0.05 | 0.05 | +0% |"
    assert table[3].startswith("| diffusion | 1000 | 0.1 | 0.004 | 0.002 | 0.001333 | 0.001 | -25% |")
    assert len(table) == 4  # a training that logged nothing has no row
