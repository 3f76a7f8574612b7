# Blender 3.4's metaball polygonizer (Bloomenthal's continuation method) on the balls of
# bench_polygonize, with the same field: a Blender ball adds stiffness * (1 - d^2 / radius^2)^3
# (our `poly` kernel with exponent 3, strength = stiffness, R = radius) and the surface is where
# the sum equals the threshold (our iso). The cube size (mb.resolution) is our voxel size.
#
# Usage (bench_polygonize --blender runs it):
#   blender -b --factory-startup --python-exit-code 3 --python blender_metaballs.py -- \
#       balls.csv RADIUS STIFFNESS THRESHOLD CUBE_SIZE out.obj
# Prints "BLENDER_TO_MESH_SECONDS <s> faces <n> vertices <m>", the time of the depsgraph
# evaluation and to_mesh() together (the polygonization runs during evaluation), and writes the
# mesh as OBJ (Blender's float32 coordinates printed in full).

import sys
import time

import bpy

argv = sys.argv[sys.argv.index("--") + 1:]
balls_path, radius, stiffness, threshold, cube, out_path = (
    argv[0], float(argv[1]), float(argv[2]), float(argv[3]), float(argv[4]), argv[5])

mb = bpy.data.metaballs.new("balls")
mb.resolution = cube
mb.render_resolution = cube
mb.threshold = threshold
with open(balls_path) as f:
    for line in f:
        if not line.strip():
            continue
        x, y, z = (float(v) for v in line.split(","))
        el = mb.elements.new(type='BALL')
        el.co = (x, y, z)
        el.radius = radius
        el.stiffness = stiffness
ob = bpy.data.objects.new("balls", mb)
bpy.context.scene.collection.objects.link(ob)

t0 = time.perf_counter()
depsgraph = bpy.context.evaluated_depsgraph_get()
evaluated = ob.evaluated_get(depsgraph)
mesh = evaluated.to_mesh()
t1 = time.perf_counter()

with open(out_path, "w") as f:
    for v in mesh.vertices:
        f.write("v %.9g %.9g %.9g\n" % tuple(v.co))
    for p in mesh.polygons:
        f.write("f " + " ".join(str(i + 1) for i in p.vertices) + "\n")
print("BLENDER_TO_MESH_SECONDS %.6f faces %d vertices %d" %
      (t1 - t0, len(mesh.polygons), len(mesh.vertices)))
evaluated.to_mesh_clear()
