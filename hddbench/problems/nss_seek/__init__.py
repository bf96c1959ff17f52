"""The benchmark's second problem, short seeking (BENCHMARK.md "The second problem").

A seek task shares the plants, controllers, lifted loop and engine of track following; it
supplies the loop's inputs (reference trajectory and feedforward, :mod:`.simulate`), its
evaluation (the toolbox's ``evseek``, :mod:`.evaluate`), its feedforward designers (table
replay :mod:`.feedforward`, final-state control :mod:`.fsc`), its run folder (:mod:`.run`) and
its report (:mod:`.report`).
"""
