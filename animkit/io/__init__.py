"""Reading glTF 2.0: containers, accessors and the document model."""
