"""Hatchling build hook: ship models/ inside the wheel as symdyn/_builtin_models.

Only regular wheels get the copy; an editable install reads models/ in the source tree, so an
edited model file takes effect without reinstalling.
"""

from __future__ import annotations

from typing import Any

from hatchling.builders.hooks.plugin.interface import BuildHookInterface


class CustomBuildHook(BuildHookInterface):
    """Adds models/ to regular wheels under symdyn/_builtin_models."""

    def initialize(self, version: str, build_data: dict[str, Any]) -> None:
        if self.target_name == "wheel" and version == "standard":
            build_data["force_include"]["models"] = "symdyn/_builtin_models"
