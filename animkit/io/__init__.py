"""Reading glTF 2.0: containers, accessors and the document model.

Modules, in the order :func:`animkit.load` uses them:

container   ``.gltf`` / ``.glb`` / ``data:`` URIs, safe file resolution, the byte budget
schema      typed, range-checked reads of JSON fields (every error carries its JSON pointer)
accessors   buffers, buffer views and accessors into NumPy arrays (strided, sparse, normalized)
meshopt     EXT_meshopt_compression buffer views (decoded for accessors)
image_header  format and size of PNG/JPEG/WebP images from their headers (the budget's input)
materials   images (Pillow, PNG/JPEG/WebP), samplers, textures, materials
meshes      primitives as triangle lists, attributes, morph targets
draco       KHR_draco_mesh_compression primitives (decoded into their accessors)
lights      KHR_lights_punctual lights and the nodes carrying them
nodes       nodes into the scene graph, scenes, cameras, skins
animations  channels and samplers into :class:`~animkit.anim.track.Track` lists
instancing  EXT_mesh_gpu_instancing instance matrices
summary     what ``animkit info`` prints
"""
