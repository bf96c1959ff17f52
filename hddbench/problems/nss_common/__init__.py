"""What the NSS benchmark's two problems share: its plant sets (modal tables, perturbations,
loop gains), its disturbances (torque, sensor, flutter, RRO) and their data files."""
