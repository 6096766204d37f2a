"""Authoring of the built-in motion library from keyframe data (see ``build``)."""

from sparring.server.library.authoring.build import build_library

__all__ = ["build_library"]
