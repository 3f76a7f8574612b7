# module scene
