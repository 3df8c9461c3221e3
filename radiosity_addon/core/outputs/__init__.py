"""What users see: values at mesh corners (corners), lightmap texels (texels), and which side of a two-sided
surface each shows (sides)."""
