# Benchmark programs: each prints timings and writes a Markdown table (docs/).
