<!-- An EXR environment map lighting a PLY mesh, seen through a thin lens,
     sampled by multijitter (tests/real_scenes, assets made by assets.py). -->
<scene version="3.0.0">
    <default name="resx" value="64"/>
    <default name="resy" value="48"/>
    <default name="spp" value="16"/>

    <integrator type="path">
        <integer name="max_depth" value="4"/>
    </integrator>

    <sensor type="thinlens">
        <float name="fov" value="40"/>
        <float name="aperture_radius" value="0.08"/>
        <float name="focus_distance" value="5"/>
        <transform name="to_world">
            <lookat origin="0, 1.2, 5" target="0, 0.1, 0" up="0, 1, 0"/>
        </transform>
        <sampler type="multijitter">
            <integer name="sample_count" value="$spp"/>
        </sampler>
        <film type="hdrfilm">
            <integer name="width" value="$resx"/>
            <integer name="height" value="$resy"/>
            <rfilter type="box"/>
        </film>
    </sensor>

    <emitter type="envmap">
        <string name="filename" value="textures/sky.exr"/>
        <float name="scale" value="1.5"/>
    </emitter>

    <shape type="ply">
        <string name="filename" value="meshes/blob.ply"/>
        <bsdf type="roughconductor">
            <string name="material" value="Au"/>
            <float name="alpha" value="0.2"/>
        </bsdf>
    </shape>

    <shape type="rectangle">
        <transform name="to_world">
            <rotate x="1" angle="-90"/>
            <scale value="4"/>
            <translate y="-1.1"/>
        </transform>
        <bsdf type="diffuse">
            <rgb name="reflectance" value="0.5, 0.5, 0.45"/>
        </bsdf>
    </shape>
</scene>
