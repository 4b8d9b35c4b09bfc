<!-- Compatibility corpus: nested includes, a <path> search folder, refs across includes,
     defaults (override with -D), a perspective camera with every parameter set. -->
<scene version="3.0.0">
  <default name="res" value="24"/>
  <default name="spp" value="2"/>
  <path value="assets"/>
  <include filename="parts/camera.xml"/>
  <include filename="parts/materials/bsdfs.xml"/>
  <include filename="parts/shapes.xml"/>
  <emitter type="constant"><rgb name="radiance" value="0.8"/></emitter>
</scene>
