<!-- A homogeneous participating medium in a glass-free box (null boundary),
     lit by a projector showing a PNG slide; volpath integrator, stratified
     sampler (tests/real_scenes, assets made by assets.py). -->
<scene version="3.0.0">
    <default name="resx" value="64"/>
    <default name="resy" value="48"/>
    <default name="spp" value="16"/>

    <integrator type="volpath">
        <integer name="max_depth" value="6"/>
    </integrator>

    <sensor type="perspective">
        <float name="fov" value="40"/>
        <transform name="to_world">
            <lookat origin="0.5, 2, 5" target="0, 0, 0" up="0, 1, 0"/>
        </transform>
        <sampler type="stratified">
            <integer name="sample_count" value="$spp"/>
        </sampler>
        <film type="hdrfilm">
            <integer name="width" value="$resx"/>
            <integer name="height" value="$resy"/>
            <rfilter type="box"/>
        </film>
    </sensor>

    <emitter type="projector">
        <transform name="to_world">
            <lookat origin="-2, 3, 3" target="0, 0, 0" up="0, 1, 0"/>
        </transform>
        <texture type="bitmap" name="irradiance">
            <string name="filename" value="textures/slide.png"/>
        </texture>
        <float name="scale" value="30"/>
        <float name="fov" value="35"/>
    </emitter>
    <emitter type="constant">
        <rgb name="radiance" value="0.03"/>
    </emitter>

    <shape type="cube">
        <transform name="to_world">
            <rotate y="1" angle="25"/>
            <scale value="0.8"/>
        </transform>
        <bsdf type="null"/>
        <medium type="homogeneous" name="interior">
            <rgb name="albedo" value="0.9, 0.8, 0.7"/>
            <float name="sigma_t" value="2.0"/>
            <phase type="hg">
                <float name="g" value="0.4"/>
            </phase>
        </medium>
    </shape>

    <shape type="rectangle">
        <transform name="to_world">
            <rotate x="1" angle="-90"/>
            <scale value="4"/>
            <translate y="-0.8"/>
        </transform>
        <bsdf type="diffuse">
            <rgb name="reflectance" value="0.6"/>
        </bsdf>
    </shape>
</scene>
