"""Animation: tracks, samplers, clips, poses, the player, skinning and morphing."""
