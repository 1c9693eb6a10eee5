"""Bridges from hrli's runtime to simulators and robots (package ``hrli.envs``).

Each bridge drives :class:`hrli.Controller` inside an environment and imports
its third-party dependency lazily, naming the extra that installs it.
"""
