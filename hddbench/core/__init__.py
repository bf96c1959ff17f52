"""The numerical core every benchmark problem shares, knowing no problem: the controller type,
exact sub-interval discretisation (:mod:`.lifting`), the lifted loop (:mod:`.loop`), the batched
multirate engine (:mod:`.simulate`), loop analysis, the PES figures, plots, memoisation, the
minimum-variance (H2 / LQG) limit of a lifted plant (:mod:`.h2`) and accurate discrete Lyapunov
equations (:mod:`.lyapunov`)."""
