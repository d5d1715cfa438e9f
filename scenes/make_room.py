#!/usr/bin/env python3
"""Writes the bundled default scenes (stdlib only; run from anywhere):

  room-spot.gltf/.bin  closed 1x1x1 room, two blocks, a spot light on the floor aimed at the ceiling
  room-area.gltf/.bin  the same room lit by a downward emissive quad of equal emitted power
  room-slab.gltf/.bin  the spot room with thin things instead of the blocks (a table whose top
                       and legs are thinner than r_0, a thin panel, a shelf against a wall),
                       seen from above: every visible surface is lit only indirectly

Units: the room spans x, z in [-0.5, 0.5] and y in [0, 1] (floor at y = 0, +Y up).
Spot intensity is radiant intensity (W/sr); emission is radiance (W/(m^2 sr)).
Powers follow ALGORITHM.md section 1. Our own work, CC0.
"""
import json
import math
import os
import struct

HERE = os.path.dirname(os.path.abspath(__file__))

GREY = (0.7, 0.7, 0.7)
RED = (0.63, 0.065, 0.05)
GREEN = (0.14, 0.45, 0.091)

# Spot light (paper's hard case): on the floor, aimed straight up.
SPOT_POS = (0.1, 0.02, -0.15)
SPOT_INTENSITY = 2.0          # W/sr, white
SPOT_INNER, SPOT_OUTER = 0.25, 0.35  # radians
# Area light replacing it: a square just under the ceiling above the spot, facing down.
AREA_HALF = 0.15              # half side -> area 0.09
AREA_Y = 0.99

# Camera: inside the room near the front wall, pitched up so it sees the lit ceiling.
CAM_POS = (0.0, 0.42, 0.48)
CAM_PITCH = 0.2              # radians, rotation about +X
CAM_YFOV = 1.1              # radians
RESOLUTION = (512, 512)


def spot_power(intensity, inner, outer):
    ci, co = math.cos(inner), math.cos(outer)
    return 2 * math.pi * intensity * ((1 - ci) + (ci - co) / 3)


def add(a, b, s=1.0):
    return tuple(a[i] + s * b[i] for i in range(3))


def cross(a, b):
    return (a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0])


def normalize(a):
    n = math.sqrt(sum(x * x for x in a))
    return tuple(x / n for x in a)


def quad(c, u, v):
    """Square centred at c with half-axes u, v; front (CCW) side faces cross(u, v)."""
    n = normalize(cross(u, v))
    p = [add(add(c, u, -1), v, -1), add(add(c, u, 1), v, -1), add(add(c, u, 1), v, 1),
         add(add(c, u, -1), v, 1)]
    return p, [n] * 4, [0, 1, 2, 0, 2, 3]


def merge(quads):
    pos, nrm, idx = [], [], []
    for p, n, i in quads:
        base = len(pos)
        pos += p
        nrm += n
        idx += [base + k for k in i]
    return pos, nrm, idx


def box(cx, cz, half, height, angle):
    """Block standing on the floor, rotated by angle about +Y; faces point outward (no bottom)."""
    c, s = math.cos(angle), math.sin(angle)
    ex, ey, ez = (c, 0.0, -s), (0.0, 1.0, 0.0), (s, 0.0, c)
    h = height / 2
    centre = (cx, h, cz)

    def sc(v, k):
        return tuple(k * x for x in v)
    return merge([
        quad(add(centre, ex, half), sc(ey, h), sc(ez, half)),    # +X
        quad(add(centre, ex, -half), sc(ez, half), sc(ey, h)),   # -X
        quad(add(centre, ez, half), sc(ex, half), sc(ey, h)),    # +Z
        quad(add(centre, ez, -half), sc(ey, h), sc(ex, half)),   # -Z
        quad(add(centre, ey, h), sc(ez, half), sc(ex, half)),    # top, +Y
    ])


def room_objects():
    """(name, material, (positions, normals, indices)); every wall faces into the room."""
    return [
        ('floor', 'white', quad((0, 0, 0), (0.5, 0, 0), (0, 0, -0.5))),
        ('ceiling', 'white', quad((0, 1, 0), (0.5, 0, 0), (0, 0, 0.5))),
        ('back_wall', 'white', quad((0, 0.5, -0.5), (0.5, 0, 0), (0, 0.5, 0))),
        ('front_wall', 'white', quad((0, 0.5, 0.5), (-0.5, 0, 0), (0, 0.5, 0))),
        ('left_wall', 'red', quad((-0.5, 0.5, 0), (0, 0.5, 0), (0, 0, 0.5))),
        ('right_wall', 'green', quad((0.5, 0.5, 0), (0, 0, 0.5), (0, 0.5, 0))),
        ('tall_block', 'white', box(-0.26, -0.27, 0.12, 0.6, math.radians(17))),
        ('short_block', 'white', box(0.25, 0.1, 0.12, 0.3, math.radians(-17))),
    ]


def slab(centre, half):
    """Axis-aligned closed box (all six faces, outward) with half-extents `half`."""
    cx, cy, cz = centre
    hx, hy, hz = half
    return merge([
        quad((cx + hx, cy, cz), (0, hy, 0), (0, 0, hz)),    # +X
        quad((cx - hx, cy, cz), (0, 0, hz), (0, hy, 0)),    # -X
        quad((cx, cy + hy, cz), (0, 0, hz), (hx, 0, 0)),    # +Y
        quad((cx, cy - hy, cz), (hx, 0, 0), (0, 0, hz)),    # -Y
        quad((cx, cy, cz + hz), (hx, 0, 0), (0, hy, 0)),    # +Z
        quad((cx, cy, cz - hz), (0, hy, 0), (hx, 0, 0)),    # -Z
    ])


# Thin things (r_0 is 0.052 in this room): a table at x in [-0.40, -0.06], z in [0, 0.3]
# with a 0.012-thick top at height 0.4 on 0.02-wide legs, a 0.01-thick panel standing on the
# floor, and a 0.012-thick shelf touching the back wall. None is inside the spot's cone.
TABLE_TOP_Y, TABLE_THICK, LEG_HALF = 0.4, 0.012, 0.01
SLAB_CAM_POS = (0.0, 0.85, 0.49)
SLAB_CAM_PITCH = -0.7  # looking down at the table: the lit ceiling is out of view


def slab_objects():
    room = [o for o in room_objects() if not o[0].endswith('_block')]
    x0, x1, z0, z1 = -0.40, -0.06, 0.0, 0.3
    xc, zc = (x0 + x1) / 2, (z0 + z1) / 2
    top_c = TABLE_TOP_Y - TABLE_THICK / 2
    things = [('table_top', 'white', slab((xc, top_c, zc), ((x1 - x0) / 2, TABLE_THICK / 2,
                                                              (z1 - z0) / 2)))]
    leg_h = (TABLE_TOP_Y - TABLE_THICK) / 2
    for i, (lx, lz) in enumerate([(x0 + 0.03, z0 + 0.03), (x1 - 0.03, z0 + 0.03),
                                  (x0 + 0.03, z1 - 0.03), (x1 - 0.03, z1 - 0.03)]):
        things.append(('table_leg_%d' % i, 'white', slab((lx, leg_h, lz),
                                                         (LEG_HALF, leg_h, LEG_HALF))))
    things.append(("panel", "white", slab((0.3, 0.25, 0.15), (0.005, 0.25, 0.15))))
    things.append(('shelf', 'white', slab((0.25, 0.45, -0.5 + 0.075), (0.15, 0.006, 0.075))))
    return room + things


def lambert(name, rgb, double_sided=True):
    return {'name': name, 'pbrMetallicRoughness': {'baseColorFactor': list(rgb) + [1.0],
                                                   'metallicFactor': 0.0, 'roughnessFactor': 1.0},
            'doubleSided': double_sided}


def write(stem, objects, materials, extra_nodes, extensions, extensions_used, extras):
    blob = bytearray()
    views, accessors, meshes, nodes = [], [], [], []
    mat_index = {m['name']: i for i, m in enumerate(materials)}

    def view(data, target):
        views.append({'buffer': 0, 'byteOffset': len(blob), 'byteLength': len(data),
                      'target': target})
        blob.extend(data)
        while len(blob) % 4:
            blob.append(0)
        return len(views) - 1

    triangles = 0
    for name, mat, (pos, nrm, idx) in objects:
        flat = [x for p in pos for x in p]
        pv = view(struct.pack('<%df' % len(flat), *flat), 34962)
        lo = [min(p[k] for p in pos) for k in range(3)]
        hi = [max(p[k] for p in pos) for k in range(3)]
        # min/max as the float32 values stored, so validators compare equal
        f32 = [struct.unpack('<f', struct.pack('<f', x))[0] for x in lo + hi]
        accessors.append({'bufferView': pv, 'componentType': 5126, 'count': len(pos),
                          'type': 'VEC3', 'min': f32[:3], 'max': f32[3:]})
        flatn = [x for n in nrm for x in n]
        nv = view(struct.pack('<%df' % len(flatn), *flatn), 34962)
        accessors.append({'bufferView': nv, 'componentType': 5126, 'count': len(nrm),
                          'type': 'VEC3'})
        iv = view(struct.pack('<%dI' % len(idx), *idx), 34963)
        accessors.append({'bufferView': iv, 'componentType': 5125, 'count': len(idx),
                          'type': 'SCALAR'})
        a = len(accessors)
        meshes.append({'name': name, 'primitives': [{
            'attributes': {'POSITION': a - 3, 'NORMAL': a - 2}, 'indices': a - 1,
            'material': mat_index[mat], 'mode': 4}]})
        nodes.append({'name': name, 'mesh': len(meshes) - 1})
        triangles += len(idx) // 3
    nodes += extra_nodes
    extras = dict(extras, triangles=triangles, render_resolution=list(RESOLUTION))
    gltf = {
        'asset': {'version': '2.0', 'generator': 'scenes/make_room.py',
                  'copyright': 'mipgather default room, CC0 1.0', 'extras': extras},
        'scene': 0, 'scenes': [{'nodes': list(range(len(nodes)))}],
        'nodes': nodes, 'meshes': meshes, 'materials': materials,
        'accessors': accessors, 'bufferViews': views,
        'buffers': [{'uri': stem + '.bin', 'byteLength': len(blob)}],
        'cameras': [{'name': 'camera', 'type': 'perspective', 'perspective': {
            'yfov': CAM_YFOV, 'aspectRatio': RESOLUTION[0] / RESOLUTION[1], 'znear': 0.001}}],
    }
    if extensions:
        gltf['extensions'] = extensions
    if extensions_used:
        gltf['extensionsUsed'] = extensions_used
    with open(os.path.join(HERE, stem + '.bin'), 'wb') as f:
        f.write(blob)
    with open(os.path.join(HERE, stem + '.gltf'), 'w') as f:
        json.dump(gltf, f, indent=1)
        f.write('\n')
    print('%s.gltf: %d triangles, %d bytes of buffer' % (stem, triangles, len(blob)))


def main():
    half = CAM_PITCH / 2
    camera = {'name': 'camera', 'camera': 0, 'translation': list(CAM_POS),
              'rotation': [math.sin(half), 0.0, 0.0, math.cos(half)]}
    materials = [lambert('white', GREY), lambert('red', RED), lambert('green', GREEN)]
    power = spot_power(SPOT_INTENSITY, SPOT_INNER, SPOT_OUTER)

    # Spot: node -Z turned to +Y by a +90 degree rotation about X.
    spot_node = {'name': 'spot', 'translation': list(SPOT_POS),
                 'rotation': [math.sqrt(0.5), 0.0, 0.0, math.sqrt(0.5)],
                 'extensions': {'KHR_lights_punctual': {'light': 0}}}
    lights = {'KHR_lights_punctual': {'lights': [{
        'name': 'spot', 'type': 'spot', 'color': [1.0, 1.0, 1.0], 'intensity': SPOT_INTENSITY,
        'spot': {'innerConeAngle': SPOT_INNER, 'outerConeAngle': SPOT_OUTER}}]}}
    write('room-spot', room_objects(), materials, [camera, spot_node], lights,
          ['KHR_lights_punctual'], {'variant': 'spot', 'light_power_W': power})

    slab_half = SLAB_CAM_PITCH / 2
    slab_camera = {'name': 'camera', 'camera': 0, 'translation': list(SLAB_CAM_POS),
                   'rotation': [math.sin(slab_half), 0.0, 0.0, math.cos(slab_half)]}
    write('room-slab', slab_objects(), materials, [slab_camera, spot_node], lights,
          ['KHR_lights_punctual'], {'variant': 'slab', 'light_power_W': power})

    area = (2 * AREA_HALF) ** 2
    strength = power / (math.pi * area)
    light_mat = {'name': 'light', 'pbrMetallicRoughness': {
        'baseColorFactor': [0.0, 0.0, 0.0, 1.0], 'metallicFactor': 0.0, 'roughnessFactor': 1.0},
        'emissiveFactor': [1.0, 1.0, 1.0], 'doubleSided': False,
        'extensions': {'KHR_materials_emissive_strength': {'emissiveStrength': strength}}}
    centre = (SPOT_POS[0], AREA_Y, SPOT_POS[2])
    light_quad = quad(centre, (AREA_HALF, 0, 0), (0, 0, AREA_HALF))  # faces -Y
    objects = room_objects() + [('area_light', 'light', light_quad)]
    write('room-area', objects, materials + [light_mat], [camera], None,
          ['KHR_materials_emissive_strength'], {'variant': 'area', 'light_power_W': power})
    print('spot: %.4f W/sr, cone %.2f/%.2f rad -> power %.6f W' % (
        SPOT_INTENSITY, SPOT_INNER, SPOT_OUTER, power))
    print('area: %.4f m^2, radiance %.6f -> power %.6f W' % (area, strength,
                                                            math.pi * strength * area))


if __name__ == '__main__':
    main()
