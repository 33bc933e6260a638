"""The viser 3D view of IDSICE: scene objects, per-tab sessions and playback frames."""

from .scene import OrbitTrack, SatelliteScene, SceneFrame

__all__ = ["OrbitTrack", "SatelliteScene", "SceneFrame"]
