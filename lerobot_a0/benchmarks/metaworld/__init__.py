"""Meta-World MT50 through LeRobot's env: labelled scenes (`scenes`) and the benchmark run (`run`)."""
