// interp_limit: the interpolated current limited to +-1 pu (the amplifier's i_c,max: the inverse
// tables hold currents up to the node limit, 1.2 pu, beyond the attainable boundary, and
// gen/actuator_tables.py's evaluators saturate their output at +-1 pu the same way).
// Combinational; amb::golden::limit_current does the same.
module interp_limit #(
  parameter int IN_BITS = 28,
  parameter int OUT_BITS = 24,
  parameter int LIMIT = 1 << 22  // 1.0 in Q1.22
) (
  input  logic [IN_BITS-1:0]  value_i,    // signed
  output logic [OUT_BITS-1:0] value_o,    // signed, in [-LIMIT, LIMIT]
  output logic                limited_o
);

  logic signed [IN_BITS-1:0] value;
  logic over, under;
  assign value = $signed(value_i);
  assign over = value > $signed(IN_BITS'(LIMIT));
  assign under = value < -$signed(IN_BITS'(LIMIT));
  assign limited_o = over || under;
  assign value_o = over ? OUT_BITS'(LIMIT) : under ? OUT_BITS'(-LIMIT) : value_i[OUT_BITS-1:0];

endmodule
