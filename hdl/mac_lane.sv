// mac_lane: one multiply-accumulate lane of mac_engine (see mac_engine.sv for the instruction word,
// the variable map and the timing). It owns its program RAM and its copy of the variable RAM
// (every lane reads all variables through its own port A; the engine writes all copies at once
// through port B), and a five-stage pipeline, one instruction a clock:
//
//   stage 0  fetch      program RAM address = pc_q                      (registered read)
//   stage 1  operand    variable RAM address = source of the instruction (registered read)
//   stage 2  multiply   product_q = variable (24 bit) * coefficient (28 bit)   -> 4 MULT18X18
//   stage 3  accumulate acc_q = (first term of the row ? 2^21 : acc_q) + product_q
//   stage 4  write-back word = saturate24(acc_q >>> 22) (round half up: the 2^21 is already in)
//
// Starting the accumulator of each row at 2^21 instead of 0 makes the final arithmetic shift a
// round-half-up of the exact sum, (sum + 2^21) >>> 22, exactly as amb::fx::round_shift, without
// an extra adder at write-back.
//
// Program banks (PROG_BANKS = 2): the program RAM holds two banks of PROG_DEPTH words, physical
// address {bank, pc}. Fetch reads the active bank prog_bank_i, the host port (port B) the other
// one, the shadow bank; the engine exchanges them between runs. PROG_BANKS = 1: one bank, which
// the fetch and the host port share (prog_bank_i unused). PROG_INIT_FILE loads bank 0.
module mac_lane #(
  parameter int PROG_DEPTH = 1024,
  parameter int PROG_BANKS = 1,
  parameter int INDEX_BITS = 7,
  parameter PROG_INIT_FILE = "",
  localparam int CoefBits = 28,          // model coefficients, Table IV
  localparam int VarBits = 24,           // variables, Table IV
  localparam int FracBits = 22,          // fraction of both, Table IV
  localparam int AddrBits = INDEX_BITS + 1,
  localparam int InstrBits = CoefBits + 2 * AddrBits + 2,
  localparam int PcBits = $clog2(PROG_DEPTH),
  localparam int VarDepth = 4 << INDEX_BITS,
  localparam int VarAddrBits = INDEX_BITS + 2
) (
  input  logic                   clk_i,
  input  logic                   rst_ni,
  // control from the engine
  input  logic                   start_i,         // begin at pc 0 (the engine starts only when idle)
  input  logic                   bank_i,          // state bank holding x[k]
  input  logic                   prog_bank_i,     // active program bank (PROG_BANKS = 2)
  output logic                   active_o,        // fetching, or an instruction in the pipeline
  output logic                   active_next_o,   // active_o after the coming clock edge
  // write-back request (stage 4); the engine writes it at the coming clock edge
  output logic                   wb_valid_o,
  output logic [AddrBits-1:0]    wb_dest_o,       // logical destination address
  output logic [VarBits-1:0]     wb_word_o,
  output logic                   wb_saturated_o,
  // port B of this lane's copy of the variable RAM (driven by the engine, same for all lanes)
  input  logic                   var_en_i,
  input  logic                   var_we_i,
  input  logic [VarAddrBits-1:0] var_addr_i,      // physical address
  input  logic [VarBits-1:0]     var_wdata_i,
  output logic [VarBits-1:0]     var_rdata_o,
  // port B of the program RAM (host)
  input  logic                   prog_en_i,
  input  logic                   prog_we_i,
  input  logic [PcBits-1:0]      prog_addr_i,
  input  logic [InstrBits-1:0]   prog_wdata_i,
  output logic [InstrBits-1:0]   prog_rdata_o
);

  localparam int ProductBits = CoefBits + VarBits;          // 52: exact signed product
  localparam int AccBits = ProductBits + PcBits;            // a row cannot outgrow it (see engine)
  localparam int ResultLsb = FracBits;                      // bit of acc that becomes result bit 0
  localparam int ResultMsb = FracBits + VarBits - 1;        // bit of acc that becomes the sign
  localparam logic [AccBits-1:0] Half = AccBits'(1) << (FracBits - 1);   // 2^21
  localparam logic [PcBits-1:0] LastPc = PcBits'(PROG_DEPTH - 1);

  // ---- stage 0: fetch ------------------------------------------------------------------------
  logic              fetch_q, fetch_d;
  logic [PcBits-1:0] pc_q, pc_d;
  logic [InstrBits-1:0] instr;

  if (PROG_BANKS == 2) begin : g_two_banks
    dp_bram #(
      .WIDTH      (InstrBits),
      .DEPTH      (2 * PROG_DEPTH),
      .INIT_FILE  (PROG_INIT_FILE),
      .INIT_WORDS (PROG_DEPTH)
    ) u_program (
      .clk_i      (clk_i),
      .a_en_i     (fetch_q),
      .a_addr_i   ({prog_bank_i, pc_q}),
      .a_rdata_o  (instr),
      .b_en_i     (prog_en_i),
      .b_we_i     (prog_we_i),
      .b_addr_i   ({~prog_bank_i, prog_addr_i}),
      .b_wdata_i  (prog_wdata_i),
      .b_rdata_o  (prog_rdata_o)
    );
  end else begin : g_one_bank
    logic unused_prog_bank;
    assign unused_prog_bank = prog_bank_i;
    dp_bram #(
      .WIDTH      (InstrBits),
      .DEPTH      (PROG_DEPTH),
      .INIT_FILE  (PROG_INIT_FILE)
    ) u_program (
      .clk_i      (clk_i),
      .a_en_i     (fetch_q),
      .a_addr_i   (pc_q),
      .a_rdata_o  (instr),
      .b_en_i     (prog_en_i),
      .b_we_i     (prog_we_i),
      .b_addr_i   (prog_addr_i),
      .b_wdata_i  (prog_wdata_i),
      .b_rdata_o  (prog_rdata_o)
    );
  end

  // ---- stage 1: decode, operand read -----------------------------------------------------------
  logic                   valid1_q;
  logic                   stop_now;
  logic [CoefBits-1:0]    instr_coef;
  logic [AddrBits-1:0]    instr_source, instr_dest;
  logic                   instr_row_end, instr_stop;
  logic [VarAddrBits-1:0] source_addr;
  logic [VarBits-1:0]     operand;

  assign instr_coef    = instr[CoefBits-1:0];
  assign instr_source  = instr[CoefBits +: AddrBits];
  assign instr_dest    = instr[CoefBits + AddrBits +: AddrBits];
  assign instr_row_end = instr[InstrBits-2];
  assign instr_stop    = instr[InstrBits-1];

  assign stop_now = valid1_q & instr_stop;
  assign fetch_d  = start_i | (fetch_q & ~stop_now & (pc_q != LastPc));
  assign pc_d     = start_i ? '0 : (fetch_q ? pc_q + 1'b1 : pc_q);

  // x[k] is read from the current bank, inputs and outputs from the io region.
  assign source_addr = instr_source[AddrBits-1]
                     ? {2'b10, instr_source[INDEX_BITS-1:0]}
                     : {1'b0, bank_i, instr_source[INDEX_BITS-1:0]};

  dp_bram #(
    .WIDTH     (VarBits),
    .DEPTH     (VarDepth),
    .INIT_FILE ("")
  ) u_variables (
    .clk_i     (clk_i),
    .a_en_i    (valid1_q),
    .a_addr_i  (source_addr),
    .a_rdata_o (operand),
    .b_en_i    (var_en_i),
    .b_we_i    (var_we_i),
    .b_addr_i  (var_addr_i),
    .b_wdata_i (var_wdata_i),
    .b_rdata_o (var_rdata_o)
  );

  // ---- stage 2: multiply -------------------------------------------------------------------
  logic                       valid2_q, row_end2_q;
  logic [AddrBits-1:0]        dest2_q;
  logic signed [CoefBits-1:0] coef2_q;
  logic signed [ProductBits-1:0] product_d;

  assign product_d = ProductBits'($signed(operand)) * ProductBits'(coef2_q);

  // ---- stage 3: accumulate -------------------------------------------------------------------
  logic                          valid3_q, row_end3_q, row_open_q, row_open_d;
  logic [AddrBits-1:0]           dest3_q;
  logic signed [ProductBits-1:0] product_q;
  logic [AccBits-1:0]            acc_q, acc_d;

  assign acc_d = (row_open_q ? acc_q : Half) + AccBits'(product_q);
  assign row_open_d = start_i ? 1'b0 : (valid3_q ? ~row_end3_q : row_open_q);

  // ---- stage 4: round (already in) and saturate ------------------------------------------------
  logic                valid4_q;
  logic [AddrBits-1:0] dest4_q;
  logic                fits;

  // The result fits 24 bits when acc bits [AccBits-1:ResultMsb] are all equal.
  assign fits = (acc_q[AccBits-1:ResultMsb] == '0) || (acc_q[AccBits-1:ResultMsb] == '1);
  assign wb_valid_o     = valid4_q;
  assign wb_dest_o      = dest4_q;
  assign wb_saturated_o = valid4_q & ~fits;
  assign wb_word_o      = fits ? acc_q[ResultMsb:ResultLsb]
                               : {acc_q[AccBits-1], {(VarBits-1){~acc_q[AccBits-1]}}};

  assign active_o      = fetch_q | valid1_q | valid2_q | valid3_q | valid4_q;
  assign active_next_o = fetch_d | (fetch_q & ~stop_now) | valid1_q | valid2_q
                       | (valid3_q & row_end3_q);

  // ---- registers ---------------------------------------------------------------------------
  always_ff @(posedge clk_i or negedge rst_ni) begin
    if (!rst_ni) begin
      fetch_q    <= 1'b0;
      pc_q       <= '0;
      valid1_q   <= 1'b0;
      valid2_q   <= 1'b0;
      valid3_q   <= 1'b0;
      valid4_q   <= 1'b0;
      row_open_q <= 1'b0;
    end else begin
      fetch_q    <= fetch_d;
      pc_q       <= pc_d;
      valid1_q   <= fetch_q & ~stop_now;
      valid2_q   <= valid1_q;
      valid3_q   <= valid2_q;
      valid4_q   <= valid3_q & row_end3_q;
      row_open_q <= row_open_d;
    end
  end

  // Data path: no reset (qualified by the valid bits), and each stage loads only when it holds an
  // instruction, so idle clocks cost neither toggles nor simulation time.
  always_ff @(posedge clk_i) begin
    if (valid1_q) begin
      coef2_q    <= instr_coef;
      dest2_q    <= instr_dest;
      row_end2_q <= instr_row_end;
    end
    if (valid2_q) begin
      product_q  <= product_d;
      dest3_q    <= dest2_q;
      row_end3_q <= row_end2_q;
    end
    if (valid3_q) begin
      acc_q      <= acc_d;
      dest4_q    <= dest3_q;
    end
  end

endmodule
