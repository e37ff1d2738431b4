<!-- <path> folders, an <include>d material file found through one of them, a
     serialized mesh, a PNG and an EXR bitmap texture, a spot light and the
     ldsampler (tests/real_scenes, assets made by assets.py). -->
<scene version="3.0.0">
    <default name="resx" value="64"/>
    <default name="resy" value="48"/>
    <default name="spp" value="16"/>

    <path value="parts"/>
    <path value="textures"/>
    <include filename="materials.xml"/>

    <integrator type="path">
        <integer name="max_depth" value="3"/>
    </integrator>

    <sensor type="perspective">
        <float name="fov" value="45"/>
        <transform name="to_world">
            <lookat origin="0, 2.5, 4.5" target="0, 0, 0" up="0, 1, 0"/>
        </transform>
        <sampler type="ldsampler">
            <integer name="sample_count" value="$spp"/>
        </sampler>
        <film type="hdrfilm">
            <integer name="width" value="$resx"/>
            <integer name="height" value="$resy"/>
            <rfilter type="box"/>
        </film>
    </sensor>

    <emitter type="spot">
        <transform name="to_world">
            <lookat origin="1.5, 4, 2" target="0, 0, 0"/>
        </transform>
        <rgb name="intensity" value="60, 55, 50"/>
        <float name="cutoff_angle" value="30"/>
        <float name="beam_width" value="20"/>
    </emitter>
    <emitter type="constant">
        <rgb name="radiance" value="0.4"/>
    </emitter>

    <shape type="serialized">
        <string name="filename" value="meshes/blob.serialized"/>
        <transform name="to_world">
            <scale value="0.8"/>
            <translate y="0.2"/>
        </transform>
        <ref id="striped_metal"/>
    </shape>

    <shape type="rectangle">
        <transform name="to_world">
            <rotate x="1" angle="-90"/>
            <scale value="3"/>
            <translate y="-0.8"/>
        </transform>
        <ref id="checker_floor"/>
    </shape>
</scene>
