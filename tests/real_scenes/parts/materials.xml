<!-- Included by include_path.xml through its <path value="parts"/>; the
     textures are found through its <path value="textures"/>. -->
<scene version="3.0.0">
    <bsdf type="diffuse" id="checker_floor">
        <texture type="bitmap" name="reflectance">
            <string name="filename" value="checker.png"/>
            <string name="filter_type" value="nearest"/>
        </texture>
    </bsdf>

    <bsdf type="roughconductor" id="striped_metal">
        <string name="material" value="Cu"/>
        <texture type="bitmap" name="alpha">
            <string name="filename" value="roughness.exr"/>
            <boolean name="raw" value="true"/>
        </texture>
    </bsdf>
</scene>
