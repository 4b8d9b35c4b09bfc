<scene version="3.0.0">
  <bsdf type="diffuse" id="grey"><rgb name="reflectance" value="0.4"/></bsdf>
  <bsdf type="roughconductor" id="metal"><string name="material" value="Al"/><float name="alpha" value="0.2"/></bsdf>
</scene>
