<!-- Mitsuba's aov integrator (albedo, depth, shading normal) around a path
     tracer, the orthogonal sampler, an orthographic camera and a point light
     (tests/real_scenes). -->
<scene version="3.0.0">
    <default name="resx" value="64"/>
    <default name="resy" value="48"/>
    <default name="spp" value="25"/>

    <integrator type="aov">
        <string name="aovs" value="albedo:albedo,dd.y:depth,nn:sh_normal"/>
        <integrator type="path">
            <integer name="max_depth" value="3"/>
        </integrator>
    </integrator>

    <sensor type="orthographic">
        <transform name="to_world">
            <scale x="2.2" y="2.2"/>
            <lookat origin="2, 3, 5" target="0, 0, 0" up="0, 1, 0"/>
        </transform>
        <sampler type="orthogonal">
            <integer name="sample_count" value="$spp"/>
        </sampler>
        <film type="hdrfilm">
            <integer name="width" value="$resx"/>
            <integer name="height" value="$resy"/>
            <rfilter type="box"/>
        </film>
    </sensor>

    <emitter type="point">
        <point name="position" x="2" y="4" z="3"/>
        <rgb name="intensity" value="40"/>
    </emitter>
    <emitter type="constant">
        <rgb name="radiance" value="0.1"/>
    </emitter>

    <shape type="sphere">
        <point name="center" x="-0.6" y="0" z="0"/>
        <float name="radius" value="0.6"/>
        <bsdf type="roughplastic">
            <rgb name="diffuse_reflectance" value="0.7, 0.2, 0.1"/>
            <float name="alpha" value="0.15"/>
        </bsdf>
    </shape>
    <shape type="cube">
        <transform name="to_world">
            <rotate y="1" angle="30"/>
            <scale value="0.45"/>
            <translate x="0.8" y="-0.15"/>
        </transform>
        <bsdf type="diffuse">
            <rgb name="reflectance" value="0.2, 0.5, 0.8"/>
        </bsdf>
    </shape>
    <shape type="rectangle">
        <transform name="to_world">
            <rotate x="1" angle="-90"/>
            <scale value="3"/>
            <translate y="-0.6"/>
        </transform>
        <bsdf type="diffuse">
            <rgb name="reflectance" value="0.5"/>
        </bsdf>
    </shape>
</scene>
