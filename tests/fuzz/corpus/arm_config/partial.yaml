name: x
geometry: {shoulder_offset_m: 1}
