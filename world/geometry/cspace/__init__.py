"""The configuration space of disc robots (Sec 5.1, 6.3): grown obstacles, free-space components,
boundary stations and disc bitangents. See ``docs/geometry.md``, "Configuration space"."""
