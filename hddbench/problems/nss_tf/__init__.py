"""The NSS track-following problem: what is specific to its disturbance models and figures.

- :mod:`hddbench.problems.nss_tf.limit`: the minimum-variance limit of every case.
"""
