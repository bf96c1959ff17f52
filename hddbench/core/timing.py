"""Sector timing of a drive: spindle speed, servo sectors, and the sample time Ts."""

from __future__ import annotations

from dataclasses import dataclass

__all__ = ["Timing"]


@dataclass(frozen=True)
class Timing:
    """Servo timing of a drive.

    Parameters
    ----------
    rpm : float
        Spindle speed [rev/min].
    sectors : int
        Servo sectors per revolution: one PES sample each.
    torque_per_sample : int
        Torque-noise (plant input) updates per Ts; the benchmark's Tu = Ts/2 gives 2.
    """

    rpm: float
    sectors: int
    torque_per_sample: int = 2

    @property
    def sample_time(self) -> float:
        """PES sample time Ts = 60 / rpm / sectors [s]."""
        return 60.0 / self.rpm / self.sectors

    @property
    def sample_rate_hz(self) -> float:
        """PES sample rate 1/Ts [Hz]."""
        return 1.0 / self.sample_time

    @property
    def revolution_hz(self) -> float:
        """Spindle frequency rpm/60 [Hz]."""
        return self.rpm / 60.0
