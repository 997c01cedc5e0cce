"""Reading glTF 2.0: containers, accessors and the document model.

Modules, in the order :func:`animkit.load` uses them:

container   ``.gltf`` / ``.glb`` / ``data:`` URIs, safe file resolution, the byte budget
schema      typed, range-checked reads of JSON fields (every error carries its JSON pointer)
accessors   buffers, buffer views and accessors into NumPy arrays (strided, sparse, normalized)
materials   images (Pillow, PNG/JPEG), samplers, textures, materials
meshes      primitives as triangle lists, attributes, morph targets
nodes       nodes into the scene graph, scenes, cameras, skins
animations  channels and samplers into :class:`~animkit.anim.track.Track` lists
summary     what ``animkit info`` prints
"""
