"""What users see: values at mesh corners (corners), lightmap texels (texels: the rasterised UV layout;
texel_values: their gathered values and the dilation; lightmaps: images and atlases), and which side
of a two-sided surface each shows (sides)."""
