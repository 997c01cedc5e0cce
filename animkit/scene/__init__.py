"""The scene graph: parent-index arrays, world matrices per depth level, cameras, skins."""
