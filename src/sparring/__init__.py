"""Sparring: a real-time animation server for a virtual kung-fu fighter facing a tracked user.

One import namespace for the repository's folders: ``sparring.server`` (the engine and the
``sparring`` CLI), ``sparring.protocol`` (the wire format), ``sparring.clients`` (the web
clients and ``sparring-replay``) and ``sparring.bench`` (benchmarks).
"""
