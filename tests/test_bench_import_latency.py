"""benchmarks/bench_import_latency.py --reduced: the GPU benchmark's code path, on the CPU in
seconds (random official-layout weights -> import -> streamed bf16 predictions)."""

import json

from bench_scripts import load_bench


def test_reduced_run_reports_latency_and_memory(tmp_path, capsys):
    output = tmp_path / "latency.json"
    report = load_bench("bench_import_latency").main(
        ["--reduced", "--repeats", "2", "--batch-sizes", "1", "3", "--output", str(output)]
    )
    assert json.loads(output.read_text()) == report
    assert report["reduced"] and report["dtype"] == "bfloat16"
    assert set(report["models"]) == {"a0_1b", "a0_170m"}
    for name, hidden in (("a0_1b", 64), ("a0_170m", 32)):
        entry = report["models"][name]
        assert entry["hidden_size"] == hidden and entry["network_parameters"] > 0
        assert [run["batch"] for run in entry["runs"]] == [1, 3]
        for run in entry["runs"]:
            assert 0 < run["latency_ms_best"] <= run["latency_ms_median"]
            assert run["peak_memory_mib"] > 0 and "RSS" in run["peak_memory_kind"]
    printed = capsys.readouterr().out
    assert "a0_1b (reduced) batch  1" in printed and f"wrote {output}" in printed
