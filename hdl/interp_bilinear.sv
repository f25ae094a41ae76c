// interp_bilinear: the inverse force-field nonlinearity i_c(F, x) by the "sum of areas"
// (section VI-A, method 1; Table III): the current at the four nearest breakpoints of a
// (30 position x 50 force) table, each weighted by the area opposite to it, summed.
//
// Numbers (DESIGN.md; the golden model amb::golden::BilinearModel does the same integer steps):
//   ports      position x/x0, force F/F_1pu, current i_c/i_c,max: 24-bit signed Q1.22 pu
//   axes       interp_axis_clamp: offset = round((v - lo) / 2^7), clamped to the table range;
//              s = (offset * scale) >> 10 = cell index (integer part) . 16-bit fraction
//   table      18-bit signed Q2.16 entries, two single-clock block RAMs: rows of even position
//              index in one, odd in the other, 64 words a row (address = row/2 * 64 + column),
//              each read at two columns (iy, iy+1) through its two ports: the four corners in one
//              clock
//   areas      x_o = weight of the odd row (x_frac if ix is even, 1 - x_frac if odd),
//              x_e = 1 - x_o (of the even row), y = y_frac (all in 2^-16),
//              A_o,hi = round(x_o y / 2^16) (A11 = x_frac y_frac, round half up),
//              A_o,lo = x_o - A_o,hi, A_e,hi = y - A_o,hi, A_e,lo = x_e - y + A_o,hi:
//              unsigned, <= 2^16, and they sum to exactly 2^16
//   result     i_c = (sum of area x entry + 2^9) >> 10: Q2.32 -> Q1.22, round half up (no
//              overflow: the areas sum to 1, so |i_c| <= max |entry| < 2), then limited to
//              +-1 pu (interp_limit; res_saturated_o says it was)
//
// Schedule (stage k register loaded k clocks after the accepting edge; 4 MULT18X18, shared):
//   S0 offsets (combinational from the ports)  -> mult m0, m1: offset x scale (x, F)
//   S1 scaled coordinates                       -> index/fraction split, odd-row weight, addresses
//   S2 addresses, x_o, x_e, y                   -> RAM read; mult m2: x_o * y
//   S3 A_o,hi, x_o, y, x_e - y, RAM data        -> areas; mult m0..m3: area x entry
//   S4 four products                            -> sum and round
//   S5 result (res_valid_o)                     : 6 clocks for one request
// m0 and m1 work at offsets 0 and 3 after an accept, m2 at 2 and 3, so a new request may not be
// accepted 1 or 3 clocks after another: back-to-back requests go in every 2 clocks (5 requests:
// 6 + 4 * 2 = 14 clocks; the paper's VHDL took 9 and 17).
//
// Tables: $readmemh of TABLE_DIR/{geometry,rows_even,rows_odd}.memh (gen/interp_tables.py). In
// simulation the plusarg +interp_bilinear_dir=DIR overrides TABLE_DIR (the Verilator wrapper sets
// it; TABLE_DIR's default is relative to build/model, where the Yosys estimate runs).
module interp_bilinear #(
  parameter TABLE_DIR = "interp/bilinear",
  parameter int X_BREAKS = 30,   // position breakpoints (rows)
  parameter int F_BREAKS = 50,   // force breakpoints (columns)
  parameter int TAG_BITS = 3     // request tag carried to the result (e.g. the bearing axis)
) (
  input  logic                clk_i,
  input  logic                rst_ni,
  // requests
  input  logic                req_valid_i,
  output logic                req_ready_o,
  input  logic [23:0]         req_position_i,  // x / x0, Q1.22
  input  logic [23:0]         req_force_i,     // F / F_1pu, Q1.22
  input  logic [TAG_BITS-1:0] req_tag_i,
  // results, in request order, no back-pressure
  output logic                res_valid_o,
  output logic [23:0]         res_current_o,   // i_c / i_c,max, Q1.22
  output logic                res_clamped_o,   // position or force was outside the table
  output logic                res_saturated_o, // the current was limited to +-1 pu
  output logic [TAG_BITS-1:0] res_tag_o,
  // batch counters (interp_batch_stats)
  output logic                busy_o,
  output logic                batch_done_o,
  output logic [15:0]         batch_cycles_o,
  output logic [7:0]          batch_requests_o,
  output logic [7:0]          batch_clamps_o
);

  localparam int VarBits = 24;
  localparam int EntryBits = 18;                  // table entries, Q2.16
  localparam int FracBits = 16;                   // cell fractions
  localparam int OffsetBits = 17;
  localparam int ScaleFrac = 10;
  localparam int ProductBits = 36;                // MULT18X18
  localparam int ColBits = $clog2(F_BREAKS);
  localparam int RowBits = $clog2(X_BREAKS);
  localparam int HalfRowBits = RowBits - 1;       // rows of one parity
  localparam int AddrBits = HalfRowBits + ColBits;
  localparam int Depth = 1 << AddrBits;
  localparam int CoordBits = RowBits + FracBits;  // scaled x: index . fraction
  localparam int CoordFBits = ColBits + FracBits; // scaled F
  localparam int One = 1 << FracBits;
  localparam int SumBits = 35;                    // |area x entry| <= 2^16 * 2^17, areas sum to 2^16

  // ---------------------------------------------------------------- tables
  // geometry.memh: x base, x scale, x limit, x edge, F base, F scale, F limit, F edge
  logic [VarBits-1:0] geometry [8];
  logic [EntryBits-1:0] rows_even [Depth];
  logic [EntryBits-1:0] rows_odd [Depth];

  initial begin : load_tables
`ifndef SYNTHESIS
    string dir;
    if (!$value$plusargs("interp_bilinear_dir=%s", dir)) begin
      dir = TABLE_DIR;
    end
    $readmemh({dir, "/geometry.memh"}, geometry);
    $readmemh({dir, "/rows_even.memh"}, rows_even);
    $readmemh({dir, "/rows_odd.memh"}, rows_odd);
`else
    $readmemh({TABLE_DIR, "/geometry.memh"}, geometry);
    $readmemh({TABLE_DIR, "/rows_even.memh"}, rows_even);
    $readmemh({TABLE_DIR, "/rows_odd.memh"}, rows_odd);
`endif
  end

  logic [VarBits-1:0] x_base, f_base;
  logic [OffsetBits-1:0] x_scale, x_limit, x_edge, f_scale, f_limit, f_edge;
  assign x_base = geometry[0];
  assign x_scale = geometry[1][OffsetBits-1:0];
  assign x_limit = geometry[2][OffsetBits-1:0];
  assign x_edge = geometry[3][OffsetBits-1:0];
  assign f_base = geometry[4];
  assign f_scale = geometry[5][OffsetBits-1:0];
  assign f_limit = geometry[6][OffsetBits-1:0];
  assign f_edge = geometry[7][OffsetBits-1:0];

  // ---------------------------------------------------------------- accept
  logic accept;
  logic [2:0] accepted_q;  // accepted_q[k]: a request was accepted k+1 clocks ago
  assign req_ready_o = !accepted_q[0] && !accepted_q[2];
  assign accept = req_valid_i && req_ready_o;

  // ---------------------------------------------------------------- S0: offsets
  logic [OffsetBits-1:0] x_offset, f_offset;
  logic x_clamped, f_clamped;

  interp_axis_clamp #(
    .VALUE_BITS(VarBits),
    .SHIFT(7),
    .OFFSET_BITS(OffsetBits)
  ) u_x_axis (
    .value_i(req_position_i),
    .base_i(x_base),
    .edge_i(x_edge),
    .limit_i(x_limit),
    .offset_o(x_offset),
    .clamped_o(x_clamped)
  );

  interp_axis_clamp #(
    .VALUE_BITS(VarBits),
    .SHIFT(7),
    .OFFSET_BITS(OffsetBits)
  ) u_f_axis (
    .value_i(req_force_i),
    .base_i(f_base),
    .edge_i(f_edge),
    .limit_i(f_limit),
    .offset_o(f_offset),
    .clamped_o(f_clamped)
  );

  logic valid0_q, valid1_q, valid2_q, valid3_q, valid4_q, valid5_q;
  logic [5:0] clamped_q;  // per stage S0..S5
  logic [TAG_BITS-1:0] tag0_q, tag1_q, tag2_q, tag3_q, tag4_q, tag5_q;
  logic [OffsetBits-1:0] x_offset0_q, f_offset0_q;

  // ---------------------------------------------------------------- multipliers
  logic signed [17:0] m0_a, m0_b, m1_a, m1_b, m2_a, m2_b, m3_a, m3_b;
  logic signed [ProductBits-1:0] m0_p, m1_p, m2_p, m3_p;
  assign m0_p = m0_a * m0_b;
  assign m1_p = m1_a * m1_b;
  assign m2_p = m2_a * m2_b;
  assign m3_p = m3_a * m3_b;

  // S3 state used by the area products
  logic [FracBits:0] a_hi3_q, x_odd3_q;
  logic [FracBits-1:0] y3_q;
  logic signed [FracBits+1:0] rest3_q;  // x_e - y
  logic [FracBits:0] area_o_hi, area_o_lo, area_e_hi, area_e_lo;
  logic signed [EntryBits-1:0] even_lo_q, even_hi_q, odd_lo_q, odd_hi_q;  // RAM outputs

  assign area_o_hi = a_hi3_q;
  assign area_o_lo = x_odd3_q - a_hi3_q;
  assign area_e_hi = (FracBits + 1)'(y3_q) - a_hi3_q;
  assign area_e_lo = (FracBits + 1)'(rest3_q + $signed({1'b0, a_hi3_q}));

  // S2 state used by m2
  logic [FracBits:0] x_odd2_q, x_even2_q;
  logic [FracBits-1:0] y2_q;

  always_comb begin
    if (valid3_q) begin  // areas x entries
      m0_a = $signed({1'b0, area_e_lo});
      m0_b = even_lo_q;
      m1_a = $signed({1'b0, area_e_hi});
      m1_b = even_hi_q;
    end else begin       // offsets x scales
      m0_a = $signed({1'b0, x_offset0_q});
      m0_b = $signed({1'b0, x_scale});
      m1_a = $signed({1'b0, f_offset0_q});
      m1_b = $signed({1'b0, f_scale});
    end
    if (valid3_q) begin
      m2_a = $signed({1'b0, area_o_hi});
      m2_b = odd_hi_q;
    end else begin       // x_o * y
      m2_a = $signed({1'b0, x_odd2_q});
      m2_b = $signed({2'b0, y2_q});
    end
    m3_a = $signed({1'b0, area_o_lo});
    m3_b = odd_lo_q;
  end

  // ---------------------------------------------------------------- S1: scaled coordinates
  logic [CoordBits-1:0] x_coord1_q;
  logic [CoordFBits-1:0] f_coord1_q;

  // ---------------------------------------------------------------- S2: split, addresses
  logic [RowBits-1:0] ix;
  logic [ColBits-1:0] iy;
  logic [FracBits-1:0] x_frac;
  logic [FracBits:0] x_frac_c;  // 1 - x_frac
  logic [HalfRowBits-1:0] even_half, odd_half;  // row / 2 of the even and the odd corner row
  logic [AddrBits-1:0] addr_even_lo, addr_odd_lo;
  logic [AddrBits-1:0] addr_even_lo2_q, addr_odd_lo2_q;
  logic [ColBits-1:0] iy2_q;

  assign ix = x_coord1_q[CoordBits-1:FracBits];
  assign x_frac = x_coord1_q[FracBits-1:0];
  assign x_frac_c = (FracBits + 1)'(One) - {1'b0, x_frac};
  assign iy = f_coord1_q[CoordFBits-1:FracBits];
  assign even_half = ix[RowBits-1:1] + HalfRowBits'(ix[0]);  // (ix + 1) / 2
  assign odd_half = ix[RowBits-1:1];
  assign addr_even_lo = {even_half, iy};
  assign addr_odd_lo = {odd_half, iy};

  // The RAMs: two registered read ports each (columns iy and iy + 1), enabled in S2.
  logic [AddrBits-1:0] addr_even_hi, addr_odd_hi;
  assign addr_even_hi = {addr_even_lo2_q[AddrBits-1:ColBits], iy2_q + 1'b1};
  assign addr_odd_hi = {addr_odd_lo2_q[AddrBits-1:ColBits], iy2_q + 1'b1};

  always_ff @(posedge clk_i) begin
    if (valid2_q) begin
      even_lo_q <= rows_even[addr_even_lo2_q];
      even_hi_q <= rows_even[addr_even_hi];
      odd_lo_q <= rows_odd[addr_odd_lo2_q];
      odd_hi_q <= rows_odd[addr_odd_hi];
    end
  end

  // ---------------------------------------------------------------- S4, S5
  logic signed [SumBits-1:0] p_even_lo4_q, p_even_hi4_q, p_odd_lo4_q, p_odd_hi4_q;
  logic signed [SumBits-1:0] sum;
  // Two-input adders: without `keep` Yosys merges the five-operand sum into one $macc and maps
  // it to a LUT adder tree about twice the size of three carry chains.
  (* keep *) logic signed [SumBits-1:0] sum_even, sum_odd;
  logic [VarBits-1:0] current, current5_q;
  logic saturated, saturated5_q;

  assign sum_even = p_even_lo4_q + p_even_hi4_q;
  assign sum_odd = p_odd_lo4_q + p_odd_hi4_q;
  assign sum = sum_even + sum_odd + SumBits'(1 << 9);

  interp_limit #(
    .IN_BITS(VarBits),
    .OUT_BITS(VarBits),
    .LIMIT(1 << 22)
  ) u_limit (
    .value_i(sum[10 +: VarBits]),
    .value_o(current),
    .limited_o(saturated)
  );

  // ---------------------------------------------------------------- registers
  always_ff @(posedge clk_i or negedge rst_ni) begin
    if (!rst_ni) begin
      accepted_q <= '0;
      valid0_q <= 1'b0;
      valid1_q <= 1'b0;
      valid2_q <= 1'b0;
      valid3_q <= 1'b0;
      valid4_q <= 1'b0;
      valid5_q <= 1'b0;
    end else begin
      accepted_q <= {accepted_q[1:0], accept};
      valid0_q <= accept;
      valid1_q <= valid0_q;
      valid2_q <= valid1_q;
      valid3_q <= valid2_q;
      valid4_q <= valid3_q;
      valid5_q <= valid4_q;
    end
  end

  always_ff @(posedge clk_i) begin
    // S0
    if (accept) begin
      x_offset0_q <= x_offset;
      f_offset0_q <= f_offset;
      clamped_q[0] <= x_clamped || f_clamped;
      tag0_q <= req_tag_i;
    end
    // S1: coordinate = offset * scale >> 10 (< cells * 2^16 by the limit)
    if (valid0_q) begin
      x_coord1_q <= m0_p[ScaleFrac +: CoordBits];
      f_coord1_q <= m1_p[ScaleFrac +: CoordFBits];
      clamped_q[1] <= clamped_q[0];
      tag1_q <= tag0_q;
    end
    // S2
    if (valid1_q) begin
      x_odd2_q <= ix[0] ? x_frac_c : {1'b0, x_frac};
      x_even2_q <= ix[0] ? {1'b0, x_frac} : x_frac_c;
      y2_q <= f_coord1_q[FracBits-1:0];
      iy2_q <= iy;
      addr_even_lo2_q <= addr_even_lo;
      addr_odd_lo2_q <= addr_odd_lo;
      clamped_q[2] <= clamped_q[1];
      tag2_q <= tag1_q;
    end
    // S3: A_o,hi = round(x_o y / 2^16)
    if (valid2_q) begin
      a_hi3_q <= m2_p[FracBits +: FracBits + 1] + (FracBits + 1)'(m2_p[FracBits-1]);
      x_odd3_q <= x_odd2_q;
      y3_q <= y2_q;
      rest3_q <= $signed({1'b0, x_even2_q}) - $signed({2'b0, y2_q});
      clamped_q[3] <= clamped_q[2];
      tag3_q <= tag2_q;
    end
    // S4: area x entry
    if (valid3_q) begin
      p_even_lo4_q <= m0_p[SumBits-1:0];
      p_even_hi4_q <= m1_p[SumBits-1:0];
      p_odd_hi4_q <= m2_p[SumBits-1:0];
      p_odd_lo4_q <= m3_p[SumBits-1:0];
      clamped_q[4] <= clamped_q[3];
      tag4_q <= tag3_q;
    end
    // S5: Q2.32 -> Q1.22, round half up
    if (valid4_q) begin
      current5_q <= current;
      saturated5_q <= saturated;
      clamped_q[5] <= clamped_q[4];
      tag5_q <= tag4_q;
    end
  end

  assign res_valid_o = valid5_q;
  assign res_current_o = current5_q;
  assign res_clamped_o = clamped_q[5];
  assign res_saturated_o = saturated5_q;
  assign res_tag_o = tag5_q;

  interp_batch_stats #(
    .CYCLE_BITS(16),
    .COUNT_BITS(8),
    .PENDING_BITS(4)
  ) u_stats (
    .clk_i(clk_i),
    .rst_ni(rst_ni),
    .accept_i(accept),
    .result_i(valid4_q),
    .clamped_i(clamped_q[4]),
    .busy_o(busy_o),
    .batch_done_o(batch_done_o),
    .batch_cycles_o(batch_cycles_o),
    .batch_requests_o(batch_requests_o),
    .batch_clamps_o(batch_clamps_o)
  );

  // Bits that carry no information: the products' top bits repeat their sign (35-bit values);
  // the sum's low bits are rounded off and its top bit repeats its sign (|i_c| < 2, see above);
  // the geometry words' spare high bits.
  logic unused_bits;
  assign unused_bits = ^{m0_p[ProductBits-1:SumBits], m1_p[ProductBits-1:SumBits],
                         m2_p[ProductBits-1:SumBits], m3_p[ProductBits-1:SumBits],
                         sum[9:0], sum[SumBits-1:10+VarBits],
                         geometry[1][VarBits-1:OffsetBits], geometry[2][VarBits-1:OffsetBits],
                         geometry[3][VarBits-1:OffsetBits], geometry[5][VarBits-1:OffsetBits],
                         geometry[6][VarBits-1:OffsetBits], geometry[7][VarBits-1:OffsetBits]};

endmodule
