"""The NSS benchmark's track-following problem (BENCHMARK.md, the first problem): its run,
streamed evaluation, analytic predictor, report, in-memory figures and sweep hooks, the
minimum-variance limit of every case (:mod:`.limit`) and the PES budget (:mod:`.budget`)."""
