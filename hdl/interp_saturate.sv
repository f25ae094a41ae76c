// interp_saturate: a signed value clamped to the range of a narrower signed width
// (amb::fx::saturate in host/golden/fixed_point.h). Combinational.
module interp_saturate #(
  parameter int IN_BITS = 28,
  parameter int OUT_BITS = 18
) (
  input  logic [IN_BITS-1:0]  value_i,
  output logic [OUT_BITS-1:0] value_o
);

  logic negative, fits;
  assign negative = value_i[IN_BITS-1];
  // fits when the bits above the result's sign bit all equal the sign
  assign fits = (value_i[IN_BITS-1:OUT_BITS-1] == '0) || (value_i[IN_BITS-1:OUT_BITS-1] == '1);
  assign value_o = fits ? value_i[OUT_BITS-1:0]
                 : negative ? {1'b1, {(OUT_BITS - 1){1'b0}}} : {1'b0, {(OUT_BITS - 1){1'b1}}};

endmodule
