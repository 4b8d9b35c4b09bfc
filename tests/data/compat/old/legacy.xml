<!-- An old (0.6.0) scene: camelCase parameter names, upgraded as Mitsuba does. -->
<scene version="0.6.0">
  <integrator type="path"><integer name="maxDepth" value="3"/></integrator>
  <sensor type="perspective">
    <float name="fov" value="50"/>
    <string name="fovAxis" value="smaller"/>
    <float name="nearClip" value="0.1"/>
    <transform name="toWorld"><lookat origin="0, 0, -3" target="0, 0, 0" up="0, 1, 0"/></transform>
    <sampler type="independent"><integer name="sampleCount" value="2"/></sampler>
    <film type="hdrfilm"><integer name="width" value="16"/><integer name="height" value="20"/></film>
  </sensor>
  <shape type="sphere"><float name="radius" value="0.7"/>
    <bsdf type="diffuse"><rgb name="diffuseReflectance" value="0.5"/></bsdf>
  </shape>
  <emitter type="constant"><rgb name="radiance" value="1"/></emitter>
</scene>
