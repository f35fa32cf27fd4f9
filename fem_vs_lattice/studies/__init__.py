"""Studies that run scenes many times: error-against-cost ladders, the stability matrix, sweeps,
and the benchmarks (`studies.benchmarks`) whose data files the report reads."""
