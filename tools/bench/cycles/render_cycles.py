# Renders a glTF scene in Blender's Cycles (CPU) with the conventions that make it comparable
# with mipgather (tools/bench/cycles/README.md says why each one is needed):
#   lights   KHR_lights_punctual intensity read as W/sr (importer lighting mode COMPAT), point
#            lights of radius 0, spots replaced by point lights with the glTF spot falloff;
#   surfaces Lambertian (Diffuse BSDF, roughness 0) fed by the base colour factor or texture,
#            alpha MASK as a cut-out, emission one-sided unless the material is doubleSided;
#   film     box filter of width 1, no denoising, no adaptive sampling, no clamping, black
#            world, linear float EXR, 64 bounces.
# One Blender process renders every --spp value in turn; each render is timed on its own
# (wall: time.time() around bpy.ops.render.render; CPU: this process's user + system time over
# the same interval, all render threads included), Blender's start-up and the import apart.
#
# blender -b --factory-startup --python-exit-code 1 --python render_cycles.py -- \
#     --scene S.gltf --width W --height H --spp 16,64 --out-prefix DIR/cycles [--threads T]
#     [--seed S] [--bounces 64]
# writes DIR/cycles-<spp>.exr and DIR/cycles.json (settings, per-render times, mean RGB).
import argparse
import json
import math
import os
import resource
import sys
import time

import bpy

# The glTF importer of Blender 3.4 uses numpy.bool, which numpy 1.24 removed.
import numpy

if not hasattr(numpy, "bool"):
    numpy.bool = bool


def parse_args():
    argv = sys.argv[sys.argv.index("--") + 1:] if "--" in sys.argv else []
    p = argparse.ArgumentParser(prog="render_cycles.py")
    p.add_argument("--scene", required=True)
    p.add_argument("--width", type=int, required=True)
    p.add_argument("--height", type=int, required=True)
    p.add_argument("--spp", default="16", help="comma-separated samples per pixel")
    p.add_argument("--out-prefix", required=True)
    p.add_argument("--threads", type=int, default=0, help="0: all cores")
    p.add_argument("--seed", type=int, default=1)
    p.add_argument("--bounces", type=int, default=64)
    a = p.parse_args(argv)
    a.spp = [int(s) for s in a.spp.split(",") if s]
    if a.width < 1 or a.height < 1 or not a.spp or min(a.spp) < 1 or a.threads < 0:
        p.error("--width, --height and --spp must be >= 1, --threads >= 0")
    return a


def cpu_seconds():
    u = resource.getrusage(resource.RUSAGE_SELF)
    return u.ru_utime + u.ru_stime


def import_scene(path):
    bpy.ops.wm.read_factory_settings(use_empty=True)
    # COMPAT: energy = 4 pi x intensity, i.e. the glTF intensity becomes Cycles' radiant
    # intensity in W/sr unchanged (SPEC would divide by 683 lm/W, RAW by 4 pi).
    bpy.ops.import_scene.gltf(filepath=path, convert_lighting_mode="COMPAT")


def linked_or_value(socket):
    """(from_socket, None) when linked, else (None, default_value)."""
    if socket.is_linked:
        return socket.links[0].from_socket, None
    v = socket.default_value
    return None, (tuple(v) if hasattr(v, "__len__") else v)


def lambertian_material(mat):
    """Replaces the importer's Principled BSDF by Diffuse + one-sided Emission (+ mask)."""
    if not mat.use_nodes:
        return False
    nt = mat.node_tree
    pbr = next((n for n in nt.nodes if n.type == "BSDF_PRINCIPLED"), None)
    out = next((n for n in nt.nodes if n.type == "OUTPUT_MATERIAL"), None)
    if pbr is None or out is None:
        return False
    base, base_value = linked_or_value(pbr.inputs["Base Color"])
    emit, emit_value = linked_or_value(pbr.inputs["Emission"])
    strength = pbr.inputs["Emission Strength"].default_value
    alpha, alpha_value = linked_or_value(pbr.inputs["Alpha"])
    # The importer keeps glTF's doubleSided as "not use_backface_culling" and MASK as CLIP.
    double_sided = not mat.use_backface_culling
    mask = mat.blend_method == "CLIP"
    cutoff = mat.alpha_threshold

    diffuse = nt.nodes.new("ShaderNodeBsdfDiffuse")
    diffuse.inputs["Roughness"].default_value = 0.0
    if base is not None:
        nt.links.new(base, diffuse.inputs["Color"])
    else:
        diffuse.inputs["Color"].default_value = base_value
    surface = diffuse.outputs["BSDF"]

    emissive = emit is not None or (strength > 0 and max(emit_value[:3]) > 0)
    if emissive:
        emission = nt.nodes.new("ShaderNodeEmission")
        if emit is not None:
            nt.links.new(emit, emission.inputs["Color"])
        else:
            emission.inputs["Color"].default_value = emit_value
        if double_sided:
            emission.inputs["Strength"].default_value = strength
        else:
            # glTF emitters are one-sided; Cycles' emit from both faces.
            geometry = nt.nodes.new("ShaderNodeNewGeometry")
            front = nt.nodes.new("ShaderNodeMath")
            front.operation = "MULTIPLY_ADD"  # backfacing * -strength + strength
            nt.links.new(geometry.outputs["Backfacing"], front.inputs[0])
            front.inputs[1].default_value = -strength
            front.inputs[2].default_value = strength
            nt.links.new(front.outputs[0], emission.inputs["Strength"])
        add = nt.nodes.new("ShaderNodeAddShader")
        nt.links.new(surface, add.inputs[0])
        nt.links.new(emission.outputs["Emission"], add.inputs[1])
        surface = add.outputs["Shader"]

    if mask:
        # mipgather cuts where alpha < cutoff, alpha read from the texture's nearest texel.
        if alpha is not None and alpha.node.type == "TEX_IMAGE":
            nearest = nt.nodes.new("ShaderNodeTexImage")
            nearest.image = alpha.node.image
            nearest.interpolation = "Closest"
            nearest.extension = alpha.node.extension
            if alpha.node.inputs["Vector"].is_linked:
                nt.links.new(alpha.node.inputs["Vector"].links[0].from_socket,
                             nearest.inputs["Vector"])
            alpha = nearest.outputs["Alpha"]
        keep = nt.nodes.new("ShaderNodeMath")
        keep.operation = "GREATER_THAN"  # alpha > cutoff - tiny, i.e. alpha >= cutoff
        if alpha is not None:
            nt.links.new(alpha, keep.inputs[0])
        else:
            keep.inputs[0].default_value = alpha_value
        keep.inputs[1].default_value = cutoff - 1e-6
        transparent = nt.nodes.new("ShaderNodeBsdfTransparent")
        mix = nt.nodes.new("ShaderNodeMixShader")
        nt.links.new(keep.outputs[0], mix.inputs["Fac"])
        nt.links.new(transparent.outputs["BSDF"], mix.inputs[1])
        nt.links.new(surface, mix.inputs[2])
        surface = mix.outputs["Shader"]
    # BLEND is opaque in mipgather: no transparency unless masked.
    nt.links.new(surface, out.inputs["Surface"])
    nt.nodes.remove(pbr)
    return True


def gltf_spot_light(obj):
    """A spot as a point light whose strength is glTF's falloff t^2 about the spot's axis,
    t = clamp((cos a - cos outer) / (cos inner - cos outer)); Cycles' own spot smooths with
    smoothstep and multiplies by cos a. Returns the new object."""
    spot = obj.data
    outer = spot.spot_size / 2
    inner = outer * (1 - spot.spot_blend)
    cos_outer, cos_inner = math.cos(outer), math.cos(inner)
    point = bpy.data.lights.new(obj.name + ".gltf-spot", type="POINT")
    point.energy = spot.energy
    point.color = spot.color
    point.shadow_soft_size = 0.0
    point.use_nodes = True
    nt = point.node_tree
    emission = next(n for n in nt.nodes if n.type == "EMISSION")
    # For a light the Normal texture coordinate is the direction of the emitted ray in the
    # light's object space; the spot shines along its local -Z.
    coords = nt.nodes.new("ShaderNodeTexCoord")
    axis = nt.nodes.new("ShaderNodeSeparateXYZ")
    nt.links.new(coords.outputs["Normal"], axis.inputs[0])
    t = nt.nodes.new("ShaderNodeMath")
    t.operation = "MULTIPLY_ADD"  # (-z - cos_outer) / (cos_inner - cos_outer)
    scale = 1.0 / max(cos_inner - cos_outer, 1e-9)
    nt.links.new(axis.outputs["Z"], t.inputs[0])
    t.inputs[1].default_value = -scale
    t.inputs[2].default_value = -cos_outer * scale
    t.use_clamp = True
    t2 = nt.nodes.new("ShaderNodeMath")
    t2.operation = "MULTIPLY"
    nt.links.new(t.outputs[0], t2.inputs[0])
    nt.links.new(t.outputs[0], t2.inputs[1])
    nt.links.new(t2.outputs[0], emission.inputs["Strength"])
    new = bpy.data.objects.new(obj.name + ".gltf-spot", point)
    new.matrix_world = obj.matrix_world.copy()
    for c in obj.users_collection:
        c.objects.link(new)
    bpy.data.objects.remove(obj)
    return new


def convert_scene():
    notes = {"materials": 0, "spots": 0, "points": 0, "other_lights": 0}
    for mat in bpy.data.materials:
        if lambertian_material(mat):
            notes["materials"] += 1
    for obj in list(bpy.data.objects):
        if obj.type != "LIGHT":
            continue
        if obj.data.type == "SPOT":
            gltf_spot_light(obj)
            notes["spots"] += 1
        elif obj.data.type == "POINT":
            obj.data.shadow_soft_size = 0.0  # the importer gives points a radius
            notes["points"] += 1
        else:
            notes["other_lights"] += 1
    return notes


def setup_render(scene, a):
    cams = [o for o in scene.objects if o.type == "CAMERA"]
    if not cams:
        raise RuntimeError("the scene has no camera")
    scene.camera = cams[0]
    scene.render.engine = "CYCLES"
    c = scene.cycles
    c.device = "CPU"
    c.seed = a.seed
    c.use_adaptive_sampling = False
    c.use_denoising = False
    c.sample_clamp_direct = 0.0
    c.sample_clamp_indirect = 0.0
    c.blur_glossy = 0.0
    c.max_bounces = c.diffuse_bounces = a.bounces
    c.transparent_max_bounces = a.bounces
    c.glossy_bounces = c.transmission_bounces = c.volume_bounces = 0
    c.pixel_filter_type = "BOX"
    c.filter_width = 1.0
    scene.render.film_transparent = False
    world = bpy.data.worlds.new("black")
    world.use_nodes = False
    world.color = (0.0, 0.0, 0.0)
    scene.world = world
    scene.render.resolution_x, scene.render.resolution_y = a.width, a.height
    scene.render.resolution_percentage = 100
    scene.render.pixel_aspect_x = scene.render.pixel_aspect_y = 1.0
    if a.threads > 0:
        scene.render.threads_mode = "FIXED"
        scene.render.threads = a.threads
    else:
        scene.render.threads_mode = "AUTO"
    scene.view_settings.view_transform = "Standard"
    scene.view_settings.look = "None"
    scene.view_settings.exposure = 0.0
    scene.view_settings.gamma = 1.0
    s = scene.render.image_settings
    s.file_format = "OPEN_EXR"
    s.color_depth = "32"
    s.exr_codec = "ZIP"
    s.color_mode = "RGB"


def mean_rgb(path):
    img = bpy.data.images.load(path)
    px = numpy.array(img.pixels[:], dtype=numpy.float64).reshape(-1, img.channels)
    m = px[:, :3].mean(axis=0)
    bpy.data.images.remove(img)
    return [float(v) for v in m]


def main():
    a = parse_args()
    t0 = time.time()
    import_scene(os.path.abspath(a.scene))
    notes = convert_scene()
    scene = bpy.context.scene
    setup_render(scene, a)
    result = {"blender": bpy.app.version_string, "scene": a.scene, "width": a.width,
              "height": a.height, "seed": a.seed, "bounces": a.bounces, "threads": a.threads,
              "converted": notes, "import_s": time.time() - t0, "renders": []}
    for spp in a.spp:
        scene.cycles.samples = spp
        path = "%s-%d.exr" % (a.out_prefix, spp)
        scene.render.filepath = path
        cpu0, wall0 = cpu_seconds(), time.time()
        bpy.ops.render.render(write_still=True)
        wall, cpu = time.time() - wall0, cpu_seconds() - cpu0
        result["renders"].append({"spp": spp, "exr": path, "render_s": wall,
                                  "render_cpu_s": cpu, "mean_rgb": mean_rgb(path)})
        print("render_cycles: %d spp: %.2f s wall, %.2f CPU-s" % (spp, wall, cpu), flush=True)
    with open(a.out_prefix + ".json", "w") as f:
        json.dump(result, f, indent=1)


main()
