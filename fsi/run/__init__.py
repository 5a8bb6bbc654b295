"""Running a scene to its outputs: the scene and its runner (scene), the
instruments (measurements, probes), the HDF5/XDMF output (io), checkpoints
(checkpoint) and the figures of a run directory (plots). Above fsi.system."""
