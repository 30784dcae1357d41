"""The CPU reference: the same pipeline in numpy, one module per OpenGL stage.

Read ``pipeline.draw`` first: it is the list of stages in the order of the OpenGL 4.5 spec
(chapters 11-17), each a call into the module of that name.
"""
